"""motorskill: motor skills by policy gradients (Peters & Schaal 2008) and
parameter-space search, from Python.

* ``Optimizer``: ask/tell in pycma's convention over motorskill's
  parameter-space methods (cmaes, pibb, power, pgpe, more, reps), minimising costs;
  with a fixed seed it draws exactly what ``motorskill learn`` draws.
* ``Dmp`` and ``Spline``: multi-DOF movement primitives (shared phase),
  one-shot imitation, noise-free and exploring rollouts with their scores.
* ``learn``: the paper's learning loop (Table 1) with any method on a Python
  task, e.g. your own simulator.

Errors are Python exceptions (ValueError, TypeError, RuntimeError) with the
one-line message the command line gives. Rust work runs with the GIL released.
"""

from ._motorskill import (
    Dmp,
    LearnResult,
    Optimizer,
    Policy,
    Rollouts,
    Spline,
    __version__,
    learn,
    methods,
)

__all__ = [
    "Dmp",
    "LearnResult",
    "Optimizer",
    "Policy",
    "Rollouts",
    "Spline",
    "__version__",
    "learn",
    "methods",
]
