"""navlab: a notebook-first kit for reinforcement learning in autonomous navigation.

The package holds everything a chapter notebook shows: simulators (:mod:`navlab.envs`),
algorithms (:mod:`navlab.agents`), one experiment module per study
(:mod:`navlab.experiments`), widgets and plotting. Notebooks only explain and call it.
"""

from navlab.budget import BUDGETS, BudgetError, resolve_budget
from navlab.seeding import seed_everything

__all__ = ["BUDGETS", "BudgetError", "resolve_budget", "seed_everything", "__version__"]
__version__ = "0.1.0"
