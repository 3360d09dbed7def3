"""Linearization of the twelve-state model: central-difference Jacobians (paper §5.2's LQR design).

:func:`linearize` gives ``(A, B)`` of :mod:`planning.flight.dynamics` at a trim point, which
:mod:`planning.flight.autopilot` splits into its longitudinal and lateral design models.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planning.flight.aircraft import AircraftParams
from planning.flight.dynamics import N_STATE, _eom_call

__all__ = ["central_jacobian", "linearize"]


@njit(cache=True, error_model="numpy")
def _eom_nb(x, delta, P):
    fm = np.empty(6)
    out = np.empty(N_STATE)
    _eom_call(x, delta, P, fm, out)
    return out


def central_jacobian(f, x0: np.ndarray, rel_step: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of ``f`` at ``x0``.

    Parameters
    ----------
    f : callable
        ``f(x) -> ndarray of shape (m,)``.
    x0 : ndarray of shape (n,)
        Point of linearization (not modified).
    rel_step : float, optional
        Column ``j`` uses the step ``rel_step * max(1, |x0[j]|)``.

    Returns
    -------
    ndarray of shape (m, n)
    """
    x0 = np.asarray(x0, float)
    columns = []
    for j in range(x0.size):
        h = rel_step * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        columns.append((f(xp) - f(xm)) / (2 * h))
    return np.column_stack(columns)


def linearize(
    params: AircraftParams | np.ndarray, x0: np.ndarray, delta0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobians of the twelve-state model at ``(x0, delta0)``.

    Parameters
    ----------
    params : AircraftParams or ndarray
        Aircraft.
    x0 : ndarray of shape (12,)
        State.
    delta0 : ndarray of shape (4,)
        Inputs (not saturated, so a trim at a limit linearizes correctly).

    Returns
    -------
    A : ndarray of shape (12, 12)
    B : ndarray of shape (12, 4)
    """
    P = params.to_array() if isinstance(params, AircraftParams) else np.asarray(params, float)
    x0 = np.asarray(x0, float)
    delta0 = np.asarray(delta0, float)
    a = central_jacobian(lambda x: _eom_nb(x, delta0, P), x0)
    # Inputs are within [-1, 1], so their step is the absolute 1e-6.
    b = central_jacobian(lambda d: _eom_nb(x0, d, P), delta0)
    return a, b
