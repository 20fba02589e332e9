"""Chapter 02's configuration: one frozen :class:`Ch02Config` per budget (:data:`CONFIG`), and the env it sets.

``run()``, ``train()`` and the other entry points of :mod:`navlab.experiments.ch02` resolve the config once
(``CONFIG(budget)``) and hand the object down; every function below them takes ``cfg``. A test builds a small
config with ``dataclasses.replace(CONFIG.smoke, timesteps=...)`` and passes it in.

What an agent's record keeps of the config is unchanged by this module: the env parameters
(:func:`env_params_for`, from ``image`` and the state) and, in ``extra``, ``timesteps``, ``kept_at`` and
``learning_rate`` (see :mod:`navlab.experiments.ch02_train`); ``budget`` is never stored or compared.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from navlab.budget import PerBudget, resolve_budget
from navlab.envs.aero import AeroForestEnv, AeroForestParams

__all__ = ["CHAPTER", "STUDY", "PAPER_DISTANCES_CM", "Ch02Config", "CONFIG", "STATES",
           "EVAL_START_OFFSET", "VALIDATION_START_OFFSET", "as_config", "resolve_config", "env_params_for", "make_env",
           "default_seeds"]

CHAPTER = "ch02"
STUDY = "tu_juang_2023"
PAPER_DISTANCES_CM = (35, 60, 75, 100, 200, 250, 300, 350, 400, 450)  # Table 1
EVAL_START_OFFSET = 0  # fixed evaluation starts 0..n-1 (forest seeds start_base + k)
VALIDATION_START_OFFSET = 10_000  # quality-floor starts, disjoint from the evaluation starts

STATES = ("depth", "rgb")
"""The DQN's state: the depth image (§4.2, §6; the chapter's) or the colour image (§4.3; a sensitivity)."""


@dataclass(frozen=True)
class Ch02Config:
    """Every size of chapter 02 at one budget. ``full`` follows Table 4 (iterations = env steps).

    DQN: ``timesteps`` trained, the weights kept at ``keep_at`` (Table 4: 140 000 at full; the run goes on
    so that the loss after 150 000 can be seen), ``learning_rate`` (Table 4: 6·10⁻⁶), replay ``buffer_size``
    (frames), ``learning_starts`` / ``target_update_interval`` / ``log_every`` (timesteps; ``log_every``: how
    often the TD loss and max Q are recorded), ``optimize_memory`` (SB3's memory-optimised buffer),
    ``image`` (H, W) pixels of the depth / colour image. Evaluation: ``n_starts`` fixed starts,
    ``scene_variants`` lateral offsets of each scripted scene, ``ultrasonic_repeats`` × ``ultrasonic_readings``
    filtered readings per Table 1 distance (the first ``ultrasonic_warmup`` discarded). ``checkpoint_every``:
    timesteps per checkpointed chunk (``None``: one ``learn`` call; a chunked run equals it). ``budget``: the
    budget this config belongs to (names the agents it trains; never stored in a record nor compared).
    """

    timesteps: int
    keep_at: int
    learning_rate: float
    buffer_size: int
    learning_starts: int
    target_update_interval: int
    log_every: int
    # full: 50 000 frames of 180 × 320 would take 5.8 GB with separate next-observations; SB3's
    # memory-optimised buffer halves that (it then treats the 300-step truncation as an episode end)
    optimize_memory: bool
    image: tuple[int, int]  # (H, W)
    n_starts: int  # ≥ 50 fixed starts at quick
    scene_variants: int
    ultrasonic_repeats: int
    checkpoint_every: int | None = None
    batch_size: int = 32  # Table 4
    gamma: float = 0.95  # Table 4
    train_freq: int = 4
    exploration_fraction: float = 0.3
    exploration_final_eps: float = 0.05
    ultrasonic_readings: int = 40
    ultrasonic_warmup: int = 10
    budget: str = field(default="custom", compare=False)


CONFIG: PerBudget[Ch02Config] = PerBudget(
    smoke=Ch02Config(timesteps=300, keep_at=300, learning_rate=1e-4, buffer_size=1_000, learning_starts=100,
                     target_update_interval=100, log_every=100, optimize_memory=False, image=(36, 64), n_starts=4,
                     scene_variants=2, ultrasonic_repeats=2, budget="smoke"),
    # at 6·10⁻⁶ nothing is learnt in 30 000 steps: the trend needs the larger rate
    quick=Ch02Config(timesteps=30_000, keep_at=30_000, learning_rate=1e-4, buffer_size=30_000, learning_starts=1_000,
                     target_update_interval=1_000, log_every=1_000, optimize_memory=False, image=(36, 64),
                     n_starts=50, scene_variants=8, ultrasonic_repeats=10, budget="quick"),
    # A full DQN (200 000 steps on 180 × 320 frames) runs for ≈ 4.6 CPU-hours (≈ 12 steps per CPU-second
    # measured on a 2-core EPYC, docs/ch02.md), so it writes its model, replay buffer and history every 20 000
    # steps into ch02_train.train_run_dir and resumes from there.
    full=Ch02Config(timesteps=200_000, keep_at=140_000, learning_rate=6e-6, buffer_size=50_000, learning_starts=1_000,
                    target_update_interval=1_000, log_every=2_000, optimize_memory=True, image=(180, 320),
                    n_starts=100, scene_variants=16, ultrasonic_repeats=20, checkpoint_every=20_000, budget="full"),
)


def as_config(cfg: Ch02Config | str | None) -> Ch02Config:
    """``cfg`` itself, or the config of the budget it names (``None``: ``$NAVLAB_BUDGET``, else quick).

    Only the public entry points that notebooks, widgets and benchmarks call with a budget name
    (:func:`make_env`, :func:`env_params_for`, ``build_model``) accept a name; everything below them takes
    the object."""
    return cfg if isinstance(cfg, Ch02Config) else CONFIG(cfg)


def resolve_config(budget: str | None, cfg: Ch02Config | None = None) -> Ch02Config:
    """The config of an entry point (``run``, ``train``, ``state_comparison``): ``cfg`` when given, else
    ``CONFIG(budget)``. Given both, ``cfg.budget`` must be the budget ``budget`` names (the agents a config
    trains are named and stored by its budget)."""
    if cfg is None:
        return CONFIG(budget)
    if budget is not None and resolve_budget(budget) != cfg.budget:
        raise ValueError(f"budget {budget!r} and a config of budget {cfg.budget!r} given together")
    return cfg


def env_params_for(cfg: Ch02Config | str | None, observation: str = "depth") -> AeroForestParams:
    """The env a config trains and evaluates on (only the image size differs; ``observation`` the state).

    ``cfg``: a :class:`Ch02Config` or a budget name (notebooks, tests)."""
    if observation not in STATES:
        raise ValueError(f"observation must be one of {', '.join(STATES)}, got {observation!r}")
    h, w = as_config(cfg).image
    return AeroForestParams(width=w, height=h, observation=observation)


def make_env(cfg: Ch02Config | str | None = "quick", observation: str = "depth", **kwargs: Any) -> AeroForestEnv:
    """:class:`~navlab.envs.aero.AeroForestEnv` of :func:`env_params_for` (``cfg``: a config or a budget name)."""
    return AeroForestEnv(env_params_for(cfg, observation), **kwargs)


def default_seeds(budget: str) -> list[int]:
    return [0] if resolve_budget(budget) == "smoke" else [0, 1, 2]
