"""``uavplan report RUN_DIR``: PNG figures and one self-contained HTML page of a run.

:func:`build_report` reads what exists of a run directory (:mod:`results.report.data`), draws
every figure it can (:mod:`~results.report.maps`, :mod:`~results.report.profiles`,
:mod:`~results.report.coverage`, :mod:`~results.report.convergence`,
:mod:`~results.report.tables`), saves each as its own PNG and writes ``report.html`` with the
figures embedded (:mod:`~results.report.html`). A run killed early, or one that only reached
the seed stage, still gives a page, which says what could not be drawn. Only a folder
without ``run.json`` is an error (:class:`~results.report.data.ReportError`).

Matplotlib (the ``plot`` extra) is imported only when a report is built; the report never
re-flies a path and never needs Ray.
"""

from __future__ import annotations

from pathlib import Path

from results.report.data import ReportError, RunData, Unavailable, load_run

__all__ = ["ReportError", "RunData", "Unavailable", "build_report", "load_run"]


def build_report(run_dir, out=None) -> Path:
    """Write the PNG figures and ``report.html`` of a run.

    Parameters
    ----------
    run_dir : path-like
        A run directory (complete or partial).
    out : path-like, optional
        Output folder, default ``run_dir/report``; created if needed.

    Returns
    -------
    pathlib.Path
        The HTML page.

    Raises
    ------
    ReportError
        If ``run_dir`` holds no readable ``run.json``.
    ImportError
        If matplotlib is not installed.
    """
    from results.report.build import build

    return build(run_dir, out)
