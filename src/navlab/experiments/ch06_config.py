"""Chapter 06's agents and configuration: the compared agents (:data:`AGENTS`), one frozen :class:`Ch06Config` per
budget (:data:`CONFIG`), the envs and SB3 models they make.

``run()``, ``train()`` and the sweep's ``sweep_run_one`` in :mod:`navlab.experiments.ch06` resolve the config once
(``CONFIG(budget)``) and hand the object down; every function below them takes ``cfg``. A test builds a small
config with ``dataclasses.replace(CONFIG.smoke, stage_steps=...)`` and passes it in.

A record keeps the config as ``extra["config"]`` = :meth:`Ch06Config.as_dict` (the sizes of the study) and its
env as :func:`recorded_env_params`; ``budget`` and ``checkpoint_every`` never enter either.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from navlab.agents.safersac.algorithm import AASPConfig, SaferSAC
from navlab.agents.safersac.extractor import ObstacleSetExtractor
from navlab.agents.safersac.fper import FPERReplayBuffer, PERReplayBuffer
from navlab.agents.safersac.observation import ObsLayout, SaferSACObservation
from navlab.budget import PerBudget, agent_set_tag, resolve_budget
from navlab.envs.aero.ch06 import CURRICULUM, Ch06Params, SaferSACNavEnv, lidar_paper_angles
from navlab.pretrained import agent_name

__all__ = ["STUDY", "CHAPTER", "EVAL_SEED", "MAP_LABELS", "THETAS", "AgentSpec", "AGENTS", "TABLE1_AGENTS",
           "TABLE2_AGENTS", "TABLE3_AGENTS", "Ch06Config", "CONFIG", "resolve_config", "default_seeds",
           "ablation_seeds", "agents_for_seed", "env_params_for", "make_env", "recorded_env_params", "aasp_config",
           "build_model", "model_class", "file_name", "agent_key"]

STUDY = "safersac"
CHAPTER = "ch06"
EVAL_SEED = 60_000
MAP_LABELS = {"map1": "Map 1", "map2": "Map 2", "map3": "Map 3"}
THETAS = (5.0, 6.0, 7.0, 8.0, 9.0, 10.0)


@dataclass(frozen=True)
class AgentSpec:
    """One compared agent: its algorithm and which SaferSAC components it has."""

    label: str
    algorithm: str  # "safersac", "sac", "td3"
    detector: str = "semantic"  # "semantic" | "udepth" (w/o SI)
    buffer: str = "fper"  # "fper" | "per" | "uniform"
    aasp: bool = True
    theta_obs: float = 8.0

    @property
    def action_box(self) -> str:
        return "envelope" if self.aasp else "base"


AGENTS: dict[str, AgentSpec] = {
    "safersac": AgentSpec("SaferSAC", "safersac"),
    "sac": AgentSpec("SAC", "sac", buffer="uniform", aasp=False),
    "td3": AgentSpec("TD3", "td3", buffer="uniform", aasp=False),
    "safersac_wo_si": AgentSpec("SaferSAC w/o SI", "safersac", detector="udepth"),
    "safersac_wo_fper": AgentSpec("SaferSAC w/o FPER", "safersac", buffer="per"),
    "safersac_wo_aasp": AgentSpec("SaferSAC w/o AASP", "safersac", aasp=False),
    **{f"safersac_theta{int(t)}": AgentSpec(f"SaferSAC θ_obs={int(t)} m", "safersac", theta_obs=t)
       for t in THETAS if t != 8.0},
}
TABLE1_AGENTS = ("safersac", "sac", "td3")
TABLE2_AGENTS = ("safersac", "safersac_wo_si", "safersac_wo_fper", "safersac_wo_aasp")
TABLE3_AGENTS = tuple("safersac" if t == 8.0 else f"safersac_theta{int(t)}" for t in THETAS)


@dataclass(frozen=True)
class Ch06Config:
    """Sizes per budget. SB3 defaults otherwise (lr 3e-4, γ 0.99, τ 0.005, train_freq 1, Adam).

    ``scale``: map size relative to the paper's; ``max_steps``: steps per episode; ``stage_steps``: training
    timesteps of the curriculum's three stages; ``random_steps``: uniform actions without updates opening each
    stage; ``buffer_size`` (transitions), ``batch_size``, ``net_arch`` (hidden units per layer); ``eval_episodes``:
    fixed tasks per map. ``checkpoint_every``: timesteps per checkpointed chunk (``None``: each stage in one
    ``learn`` call, no checkpoint; at full an agent trains for hours, ≈ 25 SaferSAC steps/s on a loaded core, so
    it runs in chunks of 10 000 steps, ≈ 7 min, and writes its model, replay buffer and histories after each).
    ``budget``: the budget the config belongs to (names and stores the agents it trains; never compared).
    ``checkpoint_every`` and ``budget`` are not part of :meth:`as_dict`, the config a record stores.
    """

    scale: float
    max_steps: int
    stage_steps: tuple[int, int, int]
    random_steps: int
    buffer_size: int
    batch_size: int
    net_arch: tuple[int, ...]
    eval_episodes: int
    learning_rate: float = 3e-4
    gamma: float = 0.99
    checkpoint_every: int | None = None
    budget: str = field(default="custom", compare=False)

    #: how training runs and what the config is called, not what is trained: left out of records
    NOT_RECORDED = ("checkpoint_every", "budget")

    def as_dict(self) -> dict[str, Any]:
        """The config a record stores (``extra["config"]``) and a chunked run checks: tuples as lists."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()
                if k not in self.NOT_RECORDED}

    def to_params(self) -> dict[str, Any]:
        """Every field, JSON-able (a sweep run's parameters carry a config this way): :meth:`from_params` reads it."""
        return {**self.as_dict(), **{k: getattr(self, k) for k in self.NOT_RECORDED}}

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> "Ch06Config":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise ValueError(f"unknown Ch06Config fields {unknown}")
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in params.items()})


CONFIG: PerBudget[Ch06Config] = PerBudget(
    smoke=Ch06Config(scale=0.4, max_steps=150, stage_steps=(150, 50, 50), random_steps=50, buffer_size=4000,
                     batch_size=32, net_arch=(32, 32), eval_episodes=1, budget="smoke"),
    quick=Ch06Config(scale=0.4, max_steps=150, stage_steps=(4000, 1500, 1500), random_steps=500,
                     buffer_size=30_000, batch_size=128, net_arch=(64, 64), eval_episodes=10, budget="quick"),
    full=Ch06Config(scale=1.0, max_steps=400, stage_steps=(120_000, 50_000, 50_000), random_steps=10_000,
                    buffer_size=200_000, batch_size=256, net_arch=(256, 256), eval_episodes=200,
                    checkpoint_every=10_000, budget="full"),
)


def resolve_config(budget: str | None, cfg: Ch06Config | None = None) -> Ch06Config:
    """The config of an entry point (``run``, ``train``): ``cfg`` when given, else ``CONFIG(budget)``. Given both,
    ``cfg.budget`` must be the budget ``budget`` names (agents are named and stored by their config's budget)."""
    if cfg is None:
        return CONFIG(budget)
    if budget is not None and resolve_budget(budget) != cfg.budget:
        raise ValueError(f"budget {budget!r} and a config of budget {cfg.budget!r} given together")
    return cfg


def default_seeds(budget: str) -> list[int]:
    """Seeds of ``navlab run/train ch06``: 0 at smoke; 0-2 at quick and full (Table 1 on three seeds; Tables 2-3 on
    :func:`ablation_seeds`)."""
    return {"smoke": [0], "quick": [0, 1, 2], "full": [0, 1, 2]}[resolve_budget(budget)]


def ablation_seeds(budget: str | None = None) -> list[int]:
    """Seeds of Tables 2-3 (ablations, θ_obs): seed 0 only at smoke and quick, 0-2 at full.

    At quick the eight ablation/θ_obs agents cost ≈ 100 min of the loaded 2-core box per seed, so only
    Table 1's three methods get seeds 1-2 (``navlab train ch06 --budget quick --seed 1-2`` trains just those);
    at full every agent gets three seeds.
    """
    return {"smoke": [0], "quick": [0], "full": [0, 1, 2]}[resolve_budget(budget)]


def agents_for_seed(budget: str, seed: int) -> list[str]:
    """The agents :func:`train` makes for ``seed``: all of Tables 1-3 on :func:`ablation_seeds`, else Table 1's."""
    return _table_agents() if seed in ablation_seeds(budget) else list(TABLE1_AGENTS)


def _table_agents() -> list[str]:
    return list(dict.fromkeys(TABLE1_AGENTS + TABLE2_AGENTS + TABLE3_AGENTS))


# ---------------------------------------------------------------------------------------------- envs
def env_params_for(spec: AgentSpec, cfg: Ch06Config, level: str = "map2") -> Ch06Params:
    return Ch06Params(level=level, scale=cfg.scale, max_steps=cfg.max_steps, action_box=spec.action_box)


def make_env(spec: AgentSpec, cfg: Ch06Config, level: str) -> SaferSACObservation:
    """The agent's view of ``level``: the raw env wrapped by SaferSAC's perception (semantic or U-depth)."""
    return SaferSACObservation(SaferSACNavEnv(env_params_for(spec, cfg, level)), detector=spec.detector)


def recorded_env_params(spec: AgentSpec, cfg: Ch06Config) -> dict[str, Any]:
    """What a pretrained record checks: the task (all levels share it but the layout), perception, layout."""
    task = env_params_for(spec, cfg).as_dict()
    task.pop("level")
    return json.loads(json.dumps({"task": task, "curriculum": list(CURRICULUM), "detector": spec.detector,
                                  "layout": asdict(ObsLayout())}))


def aasp_config(spec: AgentSpec, params: Ch06Params) -> AASPConfig:
    layout = ObsLayout()
    a, b = layout.lidar_slice
    return AASPConfig(lidar_start=a, lidar_stop=b, lidar_range=params.lidar_range,
                      lidar_angles=tuple(float(x) for x in lidar_paper_angles(params.lidar_sectors)), dt=params.dt,
                      theta_obs=spec.theta_obs, v_base=params.v_base, omega_base=params.omega_base,
                      vz_max=params.vz_max)


# ---------------------------------------------------------------------------------------------- agents
def build_model(spec: AgentSpec, env: Any, cfg: Ch06Config, seed: int) -> Any:
    """The SB3 model of ``spec`` (SaferSAC subclass, or stock SAC / TD3)."""
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    common = dict(learning_rate=cfg.learning_rate, gamma=cfg.gamma, buffer_size=cfg.buffer_size,
                  batch_size=cfg.batch_size, learning_starts=cfg.random_steps, seed=seed, device="cpu", verbose=0,
                  policy_kwargs=dict(features_extractor_class=ObstacleSetExtractor, net_arch=list(cfg.net_arch)))
    if spec.algorithm == "sac":
        return SAC("MlpPolicy", env, **common)
    if spec.algorithm == "td3":
        return TD3("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(3), 0.1 * np.ones(3)), **common)
    params = env.unwrapped.params
    buffer_cls = {"fper": FPERReplayBuffer, "per": PERReplayBuffer}[spec.buffer]
    kwargs = {"theta_obs": spec.theta_obs, "theta_prec": 10.0} if spec.buffer == "fper" else {}
    return SaferSAC("MlpPolicy", env, aasp=aasp_config(spec, params) if spec.aasp else None,
                    replay_buffer_class=buffer_cls, replay_buffer_kwargs=kwargs, **common)


def model_class(spec: AgentSpec) -> Any:
    """The SB3 class an agent of ``spec`` loads with (SaferSAC, SAC or TD3)."""
    from stable_baselines3 import SAC, TD3

    return {"sac": SAC, "td3": TD3, "safersac": SaferSAC}[spec.algorithm]


def agent_key(record_name: str) -> str:
    """The :data:`AGENTS` key of a record's file name (:func:`file_name` read back): ``safersac_full_s0`` →
    ``safersac``."""
    base = record_name.rsplit("_s", 1)[0]
    return base[: -len("_full")] if base.endswith("_full") else base


def file_name(name: str, seed: int, budget: str | None = None) -> str:
    """``safersac_s0`` for the quick set (smoke and quick), ``safersac_full_s0`` for the full set
    (:func:`navlab.budget.agent_set`): the full agents ship beside the quick ones the classroom reads."""
    return agent_name(name, agent_set_tag(budget), f"s{seed}")
