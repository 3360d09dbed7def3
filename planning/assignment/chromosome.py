"""The mTSP chromosome (paper §5.3.3, Fig. 5).

A 1-D integer array of labels. Label ``1`` opens the sub-path of the next UAV (it stands for
that UAV's start point); label ``x + 1`` is DR-x, i.e. the DR at position ``x - 1`` of
:attr:`~planning.assignment.problem.MtspProblem.dr_indices`. UAV-j gets the labels between its
``1`` and the next one; the last UAV gets those after the right-most ``1``. A chromosome is
*valid* when it starts with ``1``, holds exactly one ``1`` per UAV and every DR label exactly
once.
"""

from __future__ import annotations

import numpy as np

__all__ = ["START_LABEL", "decode", "encode", "is_valid"]

START_LABEL = 1


def decode(chromosome: np.ndarray) -> list[np.ndarray]:
    """Split a chromosome into one array of DR labels per UAV (Fig. 5).

    Parameters
    ----------
    chromosome : numpy.ndarray
        Labels, starting with ``1``.

    Returns
    -------
    list of numpy.ndarray
        ``routes[j]`` holds UAV-j's DR labels in visiting order.

    Raises
    ------
    ValueError
        If the chromosome does not start with the start label ``1``.
    """
    c = np.asarray(chromosome)
    if len(c) == 0 or c[0] != START_LABEL:
        raise ValueError("a chromosome starts with the start label 1")
    cuts = np.flatnonzero(c == START_LABEL)
    return [c[a + 1 : b].copy() for a, b in zip(cuts, [*cuts[1:], len(c)], strict=True)]


def encode(routes: list[np.ndarray]) -> np.ndarray:
    """Join per-UAV label arrays into a chromosome, each behind a ``1`` (inverse of decode)."""
    parts = []
    for r in routes:
        parts.append([START_LABEL])
        parts.append(np.asarray(r, dtype=np.int64))
    return np.concatenate(parts).astype(np.int64)


def is_valid(chromosome: np.ndarray, n_drs: int, n_uavs: int) -> bool:
    """Whether ``chromosome`` is a well-formed chromosome for ``n_drs`` DRs and ``n_uavs``."""
    c = np.asarray(chromosome)
    if c.ndim != 1 or len(c) != n_drs + n_uavs or len(c) == 0 or c[0] != START_LABEL:
        return False
    if int(np.count_nonzero(c == START_LABEL)) != n_uavs:
        return False
    labels = np.sort(c[c != START_LABEL])
    return bool(np.array_equal(labels, np.arange(2, n_drs + 2)))
