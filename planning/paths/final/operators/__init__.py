"""The final stage's operators (§5.5.2–5.5.7, SPEC §7), one module per family.

- :mod:`~planning.paths.final.operators.push` — PFFR;
- :mod:`~planning.paths.final.operators.pull` — PTDR, PTDR2, SRDR;
- :mod:`~planning.paths.final.operators.altitude` — ATES, CALT;
- :mod:`~planning.paths.final.operators.sweep` — RIDR;
- :mod:`~planning.paths.final.operators.finish` — PTFP;
- :mod:`~planning.paths.final.operators.replan` — the information operators (beyond the
  paper): cut_loops, sweep_new_area, fly_fast, descend_imaged;
- :mod:`~planning.paths.final.operators.classical` — crossover and mutation.

Importing it registers nothing: the operators are rows of the one operator table,
:data:`planning.ga.registry.OPERATORS` (descriptive names, the paper's acronyms as
aliases).
"""

from planning.paths.final.operators.altitude import ates, calt
from planning.paths.final.operators.classical import crossover, mutation
from planning.paths.final.operators.finish import ptfp
from planning.paths.final.operators.pull import ptdr, ptdr2, srdr
from planning.paths.final.operators.push import pffr
from planning.paths.final.operators.replan import (
    cut_loops,
    descend_imaged,
    fly_fast,
    sweep_new_area,
)
from planning.paths.final.operators.sweep import ridr

__all__ = ["ates", "calt", "crossover", "cut_loops", "descend_imaged", "fly_fast", "mutation",
           "pffr", "ptdr", "ptdr2", "ptfp", "ridr", "srdr", "sweep_new_area"]
