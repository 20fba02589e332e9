"""One module per study. Each module ``chNN`` defines ``EXPERIMENT``, an :class:`Experiment`.

The registry discovers them, so adding a chapter needs no edit here.
"""

from navlab.experiments.base import Experiment, ExperimentResult, available, get

__all__ = ["Experiment", "ExperimentResult", "available", "get"]
