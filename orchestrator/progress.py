"""Progress of a run: one status line on a terminal, plain log lines otherwise (SPEC §10).

Every figure shown here also lands in a table (``generations``); this is only a view.
"""

from __future__ import annotations

import math
import sys
import time

__all__ = ["Progress", "format_duration"]


def format_duration(seconds: float) -> str:
    """``h:mm:ss`` (or ``m:ss``) of ``seconds``; ``--`` when unknown."""
    if not math.isfinite(seconds) or seconds < 0:
        return "--"
    s = round(seconds)
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Reports stages and GA epochs.

    Parameters
    ----------
    stream : file-like, optional
        Where to write (default ``sys.stderr``).
    tty : bool, optional
        Force terminal (status line) or log mode; default: ``stream.isatty()``.
    quiet : bool
        Print nothing.
    """

    def __init__(self, stream=None, tty: bool | None = None, quiet: bool = False):
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)()) if tty is None else tty
        self.quiet = quiet
        self._line = False
        self._t0 = time.perf_counter()

    def _clear(self) -> None:
        if self._line:
            self.stream.write("\r\x1b[2K")
            self._line = False

    def log(self, message: str) -> None:
        """One permanent line, prefixed with the elapsed time."""
        if self.quiet:
            return
        self._clear()
        elapsed = format_duration(time.perf_counter() - self._t0)
        self.stream.write(f"[{elapsed:>7}] {message}\n")
        self.stream.flush()

    def epoch(self, stage: str, islands: list[dict], evals_per_s: float, eta_s: float) -> None:
        """Report the end of an epoch.

        Parameters
        ----------
        stage : str
            GA stage (``seed`` or ``final``).
        islands : list of dict
            One per island that ran: ``uav_id``, ``island``, ``generation``,
            ``max_generations``, ``stopped`` and its best under the reference rule (SPEC §5):
            ``best_fitness_ref``, ``best_feasible``, ``info``, ``forbidden_s`` (FRs and
            outside the ROI), ``final_error_ft`` (horizontal), ``dr_visited``, ``dr_assigned``.
        evals_per_s : float
            Evaluations per second over the stage so far.
        eta_s : float
            Estimated seconds left in the stage (upper bound: max generations).
        """
        if self.quiet:
            return
        tail = f"{evals_per_s:.1f} eval/s  ETA {format_duration(eta_s)}"
        if self.tty:
            by_uav: dict[str, list[dict]] = {}
            for r in islands:
                by_uav.setdefault(r["uav_id"], []).append(r)
            parts = []
            for uav, rs in by_uav.items():
                best = max(rs, key=lambda r: (r["best_feasible"], r["best_fitness_ref"]))
                g = min(r["generation"] for r in rs)
                parts.append(f"{uav} g{g}/{rs[0]['max_generations']} {_best_text(best, True)}")
            line = f"{stage}: " + " | ".join(parts) + "  " + tail
            self.stream.write("\r\x1b[2K" + line[:240])
            self.stream.flush()
            self._line = True
        else:
            for r in islands:
                state = " stopped" if r["stopped"] else ""
                self.log(f"{stage} {r['uav_id']} island {r['island']} generation "
                         f"{r['generation']}/{r['max_generations']} {_best_text(r, False)}"
                         f"{state}")
            self.log(f"{stage}: {tail}")

    def summary(self, stage: str, rows: list[dict]) -> None:
        """One line per UAV (and the team) of a stage's ``summary`` rows."""
        for r in rows:
            bound = (f" of a bound {r['info_bound']:.0f} ({r['info'] / r['info_bound']:.0%})"
                     if r.get("info_bound") else "")
            self.log(f"{stage} {r['uav_id']}: info {r['info']:.0f}{bound}, DRs visited "
                     f"{r['dr_visited']}/{r['dr_assigned']}, {r['forbidden_s']:.1f} s in FRs, "
                     f"{r['outside_roi_s']:.1f} s outside the ROI, final error "
                     f"{r['final_error_ft']:.0f} ft (altitude {r['final_alt_error_ft']:.0f} ft), "
                     f"min AGL {r['min_agl_ft']:.0f} ft, fitness_ref {r['fitness_ref']:.5g}"
                     f"{_ledger_text(r)}")

    def close(self) -> None:
        """End the status line."""
        if not self.quiet and self._line:
            self.stream.write("\n")
            self.stream.flush()
            self._line = False


#: The seconds ledger's classes as the summary line names them (SPEC §15).
_LEDGER_NAMES = (("ledger_new_dr_s", "new DR"), ("ledger_reimaged_dr_s", "re-imaged"),
                 ("ledger_turn_s", "turns"), ("ledger_transit_s", "transit"),
                 ("ledger_other_s", "other"))


def _ledger_text(r: dict) -> str:
    """``; seconds: new DR 24% · re-imaged 22% · …`` from a summary row, or ``""``."""
    seconds = [r.get(c, float("nan")) for c, _ in _LEDGER_NAMES]
    total = sum(seconds)
    if not total > 0:  # no ledger (NaN) or an empty mission
        return ""
    return "; seconds: " + " · ".join(f"{name} {s / total:.0%}"
                                      for (_, name), s in zip(_LEDGER_NAMES, seconds, strict=True))


def _against(r: dict, short: bool) -> str:
    """The information's references: the survey grid's and the bound (SPEC §11)."""
    parts = []
    if "survey_info" in r:
        parts.append(f"{'sv' if short else 'survey'} {r['survey_info']:.0f}")
    if "info_bound" in r:
        parts.append(f"{'bd' if short else 'bound'} {r['info_bound']:.0f}")
    return f" ({', '.join(parts)})" if parts else ""


def _best_text(r: dict, short: bool) -> str:
    """The reference best of an island (or UAV) as text."""
    ok = "feasible" if r["best_feasible"] else "infeasible"
    if "info" not in r:
        return f"ref {r['best_fitness_ref']:.5g} {ok}"
    if short:
        return (f"{r['best_fitness_ref']:.4g}{'' if r['best_feasible'] else '*'} info "
                f"{r['info']:.0f}{_against(r, True)} FR {r['forbidden_s']:.0f}s end "
                f"{r['final_error_ft']:.0f}ft DR {r['dr_visited']}/{r['dr_assigned']}")
    return (f"ref {r['best_fitness_ref']:.6g} {ok}: info {r['info']:.0f}{_against(r, False)}, "
            f"{r['forbidden_s']:.1f} s in FRs, end {r['final_error_ft']:.0f} ft, DRs "
            f"{r['dr_visited']}/{r['dr_assigned']}")

