"""Chapter 05's sizes: one :class:`Ch05Config` per budget in :data:`CONFIG`.

A module of its own because both :mod:`navlab.experiments.ch05` (the study, which re-exports
``CONFIG``, ``Ch05Config``, ``as_config`` and ``default_seeds``) and :mod:`navlab.experiments.ch05_train`
(the resumable DDPG runs, which the study imports) read it. The entry points the CLI calls (``run``,
``train``, the λ sweep) resolve ``CONFIG(budget)`` once and pass the object down.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from navlab.budget import PerBudget


@dataclass(frozen=True)
class Ch05Config:
    """The chapter's sizes at one budget (smoke: CI seconds; quick: classroom minutes; full: the paper's scale).

    Attributes:
        train_steps: environment steps per RL-IBVS seed; the paper's scale is ~1 400 episodes of up to
            400 steps (560k at full).
        eval_every: steps per training chunk, after each of which the policy is scored on the validation
            episodes and everything is saved.
        seeds: the default seeds.
        noise_seeds: pixel-noise realisations of the rhomboid run (the same for every controller).
        gains: the λ grid of the classic-IBVS sweep.
        clf_scale: classifier data-set size (1.0 = the paper's 10 000 images).
        clf_tests: evaluation tests (the paper's 6 random splits).
        clf_epochs: maximum CNN epochs (paper: 60, early stopping patience 5).
        clf_patience: early-stopping patience.
        c_grid: the C values of the 5-fold cross-validation (``None``: the paper's grid).
        cnns: the CNNs of Table 2 trained.
        grouped_models: the classifiers also trained on the split grouped by source image (``None``: all).
        difficulty: synthetic image difficulty.
        svm_solver: L-SVM's solver (:data:`navlab.vision.hog.SVM_SOLVERS`): the paper's ``"libsvm"``, or
            ``"liblinear"`` (the same hinge-loss linear SVM by dual coordinate descent, bias regularised) at full,
            where LIBSVM's cross-validation alone would take days (docs/ch05.md).
        agent_weights: which weights of each training run the chapter's tables use: ``"selected"`` (the
            checkpoint with the best score on the fixed validation starts) or ``"last"`` (the run's weights at
            ``train_steps``: the paper's choice, "the weights obtained at episode 1400", §5.3.1). Every budget uses
            ``"selected"`` until the full runs' last weights are shipped (``ddpg_last_seed<N>``, #21); the other
            choice is then the sensitivity.
        budget: the budget this config was made for: it names the training run's folder and milestone
            and the agents' records (``"custom"`` for one built by hand). A label: left out of comparisons;
            agent records store the budget they were trained at, not this object.
    """

    train_steps: int
    eval_every: int
    seeds: tuple[int, ...]
    noise_seeds: int
    gains: tuple[float, ...]
    clf_scale: float
    clf_tests: int
    clf_epochs: int
    clf_patience: int
    c_grid: tuple[float, ...] | None
    cnns: tuple[str, ...]
    grouped_models: tuple[str, ...] | None
    difficulty: str = "medium"
    svm_solver: str = "libsvm"
    agent_weights: str = "selected"
    budget: str = field(default="custom", compare=False)

    def __post_init__(self) -> None:
        if self.agent_weights not in AGENT_WEIGHTS:
            raise ValueError(f"Ch05Config.agent_weights must be one of {AGENT_WEIGHTS}, got {self.agent_weights!r}")
        if self.svm_solver not in ("libsvm", "liblinear"):  # navlab.vision.hog.SVM_SOLVERS (not imported here)
            raise ValueError(f"Ch05Config.svm_solver must be 'libsvm' or 'liblinear', got {self.svm_solver!r}")


#: the two weight choices of a training run (see :attr:`Ch05Config.agent_weights`)
AGENT_WEIGHTS = ("selected", "last")


CONFIG: PerBudget[Ch05Config] = PerBudget(
    smoke=Ch05Config(train_steps=1_500, eval_every=500, seeds=(0,), noise_seeds=2, gains=(0.5, 0.75, 1.5, 3.0),
                     clf_scale=0.015, clf_tests=2, clf_epochs=2, clf_patience=1, c_grid=(0.01, 1.0),
                     cnns=("CNN5", "CNN6"), grouped_models=("CNN5", "L2R-LR"), budget="smoke"),
    # quick keeps the CNNs the claims need (CNN1 vs CNN3: filter size; CNN5: the trade-off; CNN6: fewest maps)
    quick=Ch05Config(train_steps=50_000, eval_every=5_000, seeds=(0, 1, 2), noise_seeds=5,
                     gains=tuple(np.round(np.geomspace(0.25, 8.0, 11), 3)), clf_scale=0.05, clf_tests=2,
                     clf_epochs=8, clf_patience=3, c_grid=(1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0),
                     cnns=("CNN1", "CNN3", "CNN5", "CNN6"), grouped_models=("CNN5", "L2R-LR"), budget="quick"),
    full=Ch05Config(train_steps=560_000, eval_every=5_000, seeds=(0, 1, 2), noise_seeds=10,
                    gains=tuple(np.round(np.geomspace(0.25, 8.0, 16), 3)), clf_scale=1.0, clf_tests=6,
                    clf_epochs=60, clf_patience=5, c_grid=None,
                    cnns=("CNN1", "CNN2", "CNN3", "CNN4", "CNN5", "CNN6", "CNN7", "CNN8"), grouped_models=None,
                    svm_solver="liblinear", budget="full"),
)


def as_config(cfg: Ch05Config | str | None) -> Ch05Config:
    """``cfg`` itself if it is a :class:`Ch05Config`, else ``CONFIG(cfg)`` (a budget name, or ``None`` for
    ``$NAVLAB_BUDGET``): for the public entry points notebook 05 calls with a budget name
    (``load_models``, ``rhomboid_table``, ``lambda_sweep``, ``classifier_table``)."""
    return cfg if isinstance(cfg, Ch05Config) else CONFIG(cfg)


def default_seeds(budget: str | None = None) -> list[int]:
    """The default seeds at ``budget`` (0 at smoke, 0-2 at quick and full): ``CONFIG(budget).seeds`` as a list."""
    return list(CONFIG(budget).seeds)
