"""The final stage's chromosome (§5.5, SPEC §7): commands themselves, not blocks.

A final genome is the flat ``float32`` vector ``[heading per 1 s (N) | airspeed per 5 s (M) |
altitude per 5 s (M)]`` with ``M = ceil(N / 5)``: the paper's final chromosome holds the
headings only; CALT and ATES need the other two (SPEC §7). Headings are continuous (not
wrapped: the autopilot wraps the error), so two neighbouring commands differ by less than pi.

:func:`seed_genome` turns the best seed path's decoded commands into a final genome;
:func:`initial_population` perturbs it at randomly chosen positions (§5.5.1); :func:`decode`
gives the simulator's commands (airspeeds clipped to the commandable range, altitudes above
the terrain under the dead-reckoned track, as the seed stage's decoder does); :func:`repair`
is what every operator ends with, so no operator writes a command outside the envelope or
below terrain + minimum AGL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planning.flight.commands import (
    COMMAND_PERIOD_S,
    TERRAIN_MARGIN_FT,
    FlightEnvelope,
    clear_terrain,
)
from planning.ga.engine import GENOME_DTYPE
from planning.objective.task import Commands

__all__ = [
    "HEADING_KINK",
    "FinalLayout",
    "continuous",
    "decode",
    "initial_population",
    "repair",
    "seed_genome",
]

#: Heading offsets of the initial population's perturbations and of the classical mutation:
#: ±U(pi/10, pi/5), the seed stage's heading mutation (§5.4.3).
HEADING_KINK = (math.pi / 10, math.pi / 5)


@dataclass(frozen=True, eq=False, kw_only=True)
class FinalLayout(FlightEnvelope):
    """Shape and bounds of one UAV's final genomes.

    The :class:`~planning.flight.commands.FlightEnvelope` (start, final point, commandable
    ranges, ROI, per-5 s-block mutation rate) and:

    Parameters
    ----------
    n_steps : int
        ``N``: heading commands, one per second of mission.
    """

    n_steps: int

    @property
    def n_blocks(self) -> int:
        """``M``: airspeed and altitude commands, one per 5 s."""
        return -(-self.n_steps // COMMAND_PERIOD_S)

    @property
    def n_genes(self) -> int:
        """``N + 2 M``."""
        return self.n_steps + 2 * self.n_blocks

    def heading(self, genome: np.ndarray) -> np.ndarray:
        """View of the heading commands."""
        return genome[..., :self.n_steps]

    def airspeed(self, genome: np.ndarray) -> np.ndarray:
        """View of the airspeed commands."""
        return genome[..., self.n_steps:self.n_steps + self.n_blocks]

    def altitude(self, genome: np.ndarray) -> np.ndarray:
        """View of the altitude commands."""
        return genome[..., self.n_steps + self.n_blocks:]


def continuous(heading: np.ndarray, start: int = 0, reference: float | None = None) -> None:
    """Make ``heading[start:]`` continuous in place (each within pi of its predecessor).

    ``reference`` is the command before ``start`` (default ``heading[start - 1]``).
    """
    if start >= len(heading):
        return
    prev = heading[start - 1] if reference is None and start > 0 else reference
    seg = np.unwrap(np.asarray(heading[start:], dtype=np.float64))
    if prev is not None:
        seg += 2 * math.pi * round((float(prev) - seg[0]) / (2 * math.pi))
    heading[start:] = seg


def seed_genome(commands: Commands, layout: FinalLayout) -> np.ndarray:
    """The final genome of decoded commands (the best seed path's, §5.5.1)."""
    g = np.concatenate([commands.heading_cmd_rad, commands.airspeed_cmd_fps, commands.alt_cmd_ft])
    if g.size != layout.n_genes:
        raise ValueError(f"commands of {commands.heading_cmd_rad.size} s do not fit a layout "
                         f"of {layout.n_steps} s")
    return repair(g, layout)


def repair(genome: np.ndarray, layout: FinalLayout, summary=None,
           terrain=None) -> np.ndarray:
    """A valid ``float32`` copy of ``genome``: the bounds every operator keeps.

    Headings are made continuous; airspeeds clipped to the commandable range; altitudes at
    least :attr:`FinalLayout.min_alt_ft`, and — given a parent's ``summary`` and the
    ``terrain`` — at least minimum AGL + margin above the highest terrain under the parent's
    flown positions in the command's own 5 s window and the next (where the operator's new
    track is not known yet, the parent's is the best estimate; the decoder repeats the check on
    the new track).
    """
    g = np.array(genome, dtype=np.float64)
    h = layout.heading(g)
    h[:] = np.nan_to_num(h)
    continuous(h)
    lo, hi = layout.airspeed_fps
    v = layout.airspeed(g)
    v[:] = np.clip(np.nan_to_num(v, nan=lo), lo, hi)
    a = layout.altitude(g)
    a[:] = np.maximum(np.nan_to_num(a, nan=layout.min_alt_ft), layout.min_alt_ft)
    if summary is not None and terrain is not None and len(summary) > 1:
        n = min(layout.n_steps, len(summary) - 1)
        ground = np.asarray(terrain.height_at(*_clip(summary.east[:n], summary.north[:n],
                                                     layout.roi_ft)), dtype=np.float64)
        window = np.maximum.reduceat(ground, np.arange(0, n, COMMAND_PERIOD_S))
        ahead = np.maximum(window, np.append(window[1:], window[-1:]))
        k = len(ahead)
        a[:k] = np.maximum(a[:k], ahead + layout.min_agl_ft + TERRAIN_MARGIN_FT)
    return g.astype(GENOME_DTYPE)


def _clip(east, north, roi_ft):
    return (np.clip(np.asarray(east, dtype=np.float64), 0.0, roi_ft[0]),
            np.clip(np.asarray(north, dtype=np.float64), 0.0, roi_ft[1]))


def decode(genome: np.ndarray, layout: FinalLayout, terrain=None) -> Commands:
    """The simulator's commands of a final genome (module docstring)."""
    g = np.asarray(genome, dtype=np.float64)
    heading = layout.heading(g).copy()
    lo, hi = layout.airspeed_fps
    airspeed = np.clip(layout.airspeed(g), lo, hi)
    alt = np.maximum(layout.altitude(g), layout.min_alt_ft)
    if terrain is not None:
        alt = clear_terrain(heading, airspeed, alt, layout.start, layout.roi_ft, terrain,
                            layout.min_agl_ft)
    return Commands(heading, airspeed, alt)


def initial_population(genome: np.ndarray, layout: FinalLayout, size: int,
                       rng: np.random.Generator, others=()) -> np.ndarray:
    """``(size, N + 2 M)``: ``genome``, ``others`` as they are, then perturbed copies of ``genome``.

    §5.5.1: "created by changing the randomly selected position of SEED_PATH". Each copy gets
    one to three heading kinks: a random 5 s block whose headings turn by ±U(pi/10, pi/5).
    ``others`` are further starting paths (the survey grid, SPEC §11) kept unperturbed beside
    the first.
    """
    pop = np.empty((size, layout.n_genes), dtype=GENOME_DTYPE)
    pop[0] = genome
    kept = [np.asarray(g) for g in others][:size - 1]
    for i, g in enumerate(kept):
        pop[1 + i] = repair(g, layout)
    for i in range(1 + len(kept), size):
        g = np.array(genome, dtype=np.float64)
        for _ in range(int(rng.integers(1, 4))):
            kink(g, layout, int(rng.integers(layout.n_blocks)), rng)
        pop[i] = repair(g, layout)
    return pop


def kink(genome: np.ndarray, layout: FinalLayout, block: int,
         rng: np.random.Generator) -> None:
    """Turn the headings of 5 s block ``block`` by ±U(pi/10, pi/5), in place."""
    lo, hi = HEADING_KINK
    h = layout.heading(genome)
    a = block * COMMAND_PERIOD_S
    h[a:a + COMMAND_PERIOD_S] += (lo + rng.random() * (hi - lo)) * rng.choice((-1.0, 1.0))
