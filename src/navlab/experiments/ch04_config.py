"""Chapter 04's names, settings and config (study 001): scenarios, seeds, PPO settings, :data:`CONFIG`.

The lowest of chapter 04's modules (:mod:`navlab.experiments.ch04` re-exports all of it): the rest of the
chapter (``ch04_eval``, ``ch04_train``, ``ch04_compare``, ``ch04_claims``) imports from here, never the reverse.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any

from navlab.budget import PerBudget, agent_set_tag, resolve_budget
from navlab.envs.usv import RewardConfig, USVParams
from navlab.pretrained import agent_name

STUDY = "maritime_reward_tradeoffs"
CHAPTER = "ch04"
SCENARIOS: tuple[str, ...] = ("CA1", "CA2", "CA3")
#: the agent each scenario's disturbance rows use (Tables 2-4)
DISTURBED_AGENT: dict[str, str] = {"CA1": "C_2_1", "CA2": "C_1_3", "CA3": "C_2_1"}
#: evaluation variation k of scenario s is ``reset(seed=EVAL_SEED + 1000 * index(s) + k)``
EVAL_SEED = 900_000
#: validation variations for training curves: other seeds than the evaluation ones
VALIDATION_SEED = 800_000


# ------------------------------------------------------------------ PPO settings
#: the PPO hyperparameters :class:`PPOConfig` holds (SB3 ``PPO.__init__`` keywords)
PPO_FIELDS = ("learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range",
              "ent_coef", "vf_coef", "max_grad_norm", "normalize_advantage")


def sb3_ppo_defaults() -> dict[str, Any]:
    """SB3's own defaults for :data:`PPO_FIELDS`, read from ``stable_baselines3.PPO.__init__``'s
    signature (so they follow the installed SB3, never a copied number)."""
    from stable_baselines3 import PPO

    sig = inspect.signature(PPO.__init__)
    return {k: sig.parameters[k].default for k in PPO_FIELDS}


_SB3 = sb3_ppo_defaults()


@dataclass(frozen=True)
class PPOConfig:
    """SB3 PPO hyperparameters. The defaults are SB3's own (read from SB3 at import): the paper
    trains SB3 PPO and gives no hyperparameters, so SB3's defaults are the faithful reading.

    ``net_arch=None`` is SB3's default policy for ``MlpPolicy`` (separate 64-64 tanh actor and
    critic). ``name`` labels the setting in agent names and records (``"sb3_defaults"`` adds no
    suffix to an agent's name)."""

    name: str = "sb3_defaults"
    learning_rate: float = _SB3["learning_rate"]
    n_steps: int = _SB3["n_steps"]
    batch_size: int = _SB3["batch_size"]
    n_epochs: int = _SB3["n_epochs"]
    gamma: float = _SB3["gamma"]
    gae_lambda: float = _SB3["gae_lambda"]
    clip_range: float = _SB3["clip_range"]
    ent_coef: float = _SB3["ent_coef"]
    vf_coef: float = _SB3["vf_coef"]
    max_grad_norm: float = _SB3["max_grad_norm"]
    normalize_advantage: bool = _SB3["normalize_advantage"]
    net_arch: tuple[int, ...] | None = None

    def kwargs(self) -> dict[str, Any]:
        """Keywords for ``stable_baselines3.PPO``."""
        kw = {k: getattr(self, k) for k in PPO_FIELDS}
        if self.net_arch is not None:
            import torch

            kw["policy_kwargs"] = {"net_arch": list(self.net_arch), "activation_fn": torch.nn.Tanh}
        return kw


#: The named PPO settings. ``sb3_defaults`` is the reproduction setting at every budget; ``tuned`` is
#: the kit's earlier tuning (n_steps 1024, batch 128, 5 epochs), kept as a documented sensitivity
#: (agents named ``<scenario>_<C_i_j>_tuned_s<seed>``).
PPO_SETTINGS: dict[str, PPOConfig] = {
    "sb3_defaults": PPOConfig(),
    "tuned": PPOConfig(name="tuned", n_steps=1024, batch_size=128, n_epochs=5),
}
DEFAULT_PPO = "sb3_defaults"


def ppo_setting(ppo: str | PPOConfig | None = None) -> PPOConfig:
    """The :class:`PPOConfig` named ``ppo`` (``None``: :data:`DEFAULT_PPO`); a clear error names the known ones."""
    if isinstance(ppo, PPOConfig):
        return ppo
    name = ppo or DEFAULT_PPO
    if name not in PPO_SETTINGS:
        raise ValueError(f"unknown PPO setting {name!r}; known: {', '.join(PPO_SETTINGS)}")
    return PPO_SETTINGS[name]


@dataclass(frozen=True)
class Ch04Config:
    """The chapter's sizes at one budget (:data:`CONFIG` holds one per budget). Full is the paper's:
    240 000 steps, 150 curriculum episodes, 400 D2 episodes, 200 evaluation variations.

    ``train_steps``: PPO timesteps per agent; ``curriculum_episodes``: obstacle-free episodes opening
    training (§2.2.4); ``d2_episodes``: episodes of D2's continued training with wind and waves;
    ``eval_episodes``: fixed evaluation variations per agent and scenario; the training curve is the success
    on ``validation_episodes`` fixed validation variations every ``eval_every`` steps. ``allocation``:
    ``None`` is the env's default, the paper's force/moment action [X, Y, N] (Eq. 2) through thrust
    allocation (Eq. 1); ``"direct"`` (raw thruster forces) is a documented option. ``ppo``: the default PPO
    setting (:data:`PPO_SETTINGS`). ``budget``: the budget the config belongs to (names and stores the agents
    it trains; never compared, and no record stores a Ch04Config: records keep ``asdict(ppo)`` and the sizes
    they used one by one)."""

    train_steps: int
    curriculum_episodes: int
    d2_episodes: int
    eval_episodes: int
    eval_every: int
    validation_episodes: int
    allocation: str | None = None
    ppo: PPOConfig = field(default_factory=PPOConfig)
    budget: str = field(default="custom", compare=False)


#: One whole config per budget (the values the shipped agents were trained with: do not change them).
CONFIG: PerBudget[Ch04Config] = PerBudget(
    smoke=Ch04Config(train_steps=1024, curriculum_episodes=1, d2_episodes=2, eval_episodes=3, eval_every=512,
                     validation_episodes=2, budget="smoke"),
    quick=Ch04Config(train_steps=40_000, curriculum_episodes=40, d2_episodes=60, eval_episodes=200, eval_every=5_000,
                     validation_episodes=10, budget="quick"),
    full=Ch04Config(train_steps=240_000, curriculum_episodes=150, d2_episodes=400, eval_episodes=200,
                    eval_every=20_000, validation_episodes=20, budget="full"),
)


def resolve_config(budget: str | None = None, cfg: Ch04Config | None = None) -> Ch04Config:
    """The config of an entry point (``run``, ``train``, the sweep): ``cfg`` when given (a test's small config,
    ``dataclasses.replace(CONFIG.smoke, ...)``), else ``CONFIG(budget)``. Given both, ``cfg.budget`` must be the
    budget ``budget`` names (agents are named and stored by their config's budget)."""
    if cfg is None:
        return CONFIG(budget)
    if budget is not None and resolve_budget(budget) != cfg.budget:
        raise ValueError(f"budget {budget!r} and a config of budget {cfg.budget!r} given together")
    return cfg


def as_config(cfg: "Ch04Config | str | None") -> Ch04Config:
    """For the public functions notebooks, tests and tools call with a budget *name* (``train_agent``,
    ``evaluate_grid``, ``reward_episodes``, ...): a :class:`Ch04Config` passes through, a budget name (or
    ``None``: ``$NAVLAB_BUDGET``) is resolved here, once. Inside the chapter the object is passed down."""
    return cfg if isinstance(cfg, Ch04Config) else CONFIG(cfg)


def chapter_allocation(cfg: Ch04Config | None = None) -> str:
    """The allocation mode the chapter's agents use (:attr:`Ch04Config.allocation` of ``cfg``, else the env's
    default). Every budget's config has the same (``None``: the env's default), so ``cfg=None`` reads quick's."""
    return (cfg or CONFIG.quick).allocation or USVParams().allocation


def reward_for(agent: str) -> RewardConfig:
    """Table 1 weights of ``"C_i_j"`` (any suffix such as ``_D1``, ``_D2``, ``_tuned`` is ignored)."""
    return RewardConfig.from_name("_".join(agent.split("_")[:3]))


def env_params(scenario: str, agent: str, disturbance: bool = False, allocation: str | None = None) -> USVParams:
    """The env parameters an agent is trained / evaluated with."""
    return USVParams(scenario=scenario, reward=reward_for(agent), allocation=allocation or chapter_allocation(),
                     disturbance=disturbance)


def agent_file_name(scenario: str, agent: str, seed: int, ppo: str = DEFAULT_PPO, budget: str = "quick") -> str:
    """``CA1_C_2_3_s0``; with another PPO setting than SB3's defaults ``CA1_C_2_3_tuned_s0``; an agent of
    the full set (``budget="full"``, :func:`agent_set`) ``CA1_C_2_3_full_s0`` / ``CA1_C_2_3_tuned_full_s0``."""
    return agent_name(scenario, agent, "" if ppo == DEFAULT_PPO else ppo, agent_set_tag(budget), f"s{seed}")


def custom_agent_name(reward: RewardConfig, scenario: str, seed: int) -> str:
    """The store name of an agent trained with weights off the Table 1 grid (:func:`train_with_reward`),
    e.g. ``CA1_oa0.3_tc0.05_d5_b25_s0``."""
    return agent_name(scenario, f"oa{reward.gamma_oa:g}", f"tc{reward.gamma_tc:g}", f"d{reward.delta:g}",
                      f"b{reward.beta:g}", f"s{seed}")


#: Exercise 3's untested pair (γ_OA, γ_TC) on CA1; ``navlab train ch04`` ships its agent so the
#: notebook's quick run loads it instead of training it (the student's own pairs are trained)
EXERCISE_PAIR = (0.3, 0.05)


def exercise_reward() -> RewardConfig:
    return RewardConfig(gamma_oa=EXERCISE_PAIR[0], gamma_tc=EXERCISE_PAIR[1])


#: episodes of the quality check every shipped agent must pass (the first fixed evaluation variations)
QUALITY_EPISODES = 10


def quality_floor(success_rate: float, episodes: int = QUALITY_EPISODES) -> dict:
    """The floor recorded with an agent, from its success over ``episodes`` check episodes.

    An agent that reached the target in at least 80 % of them must keep at least 50 %; one at
    20-80 % must keep at least 10 %; one below 20 % has learned nothing worth a floor at this budget
    (``min`` is ``None`` and ``reason`` says so: the paper's grid ships such agents as findings).
    """
    floor = {"metric": "success_rate", "episodes": int(episodes), "measured": round(float(success_rate), 3)}
    if success_rate >= 0.8:
        return {**floor, "min": 0.5}
    if success_rate >= 0.2:
        return {**floor, "min": 0.1}
    return {**floor, "min": None, "reason": f"reached the target in {success_rate:.0%} of the check episodes "
                                              "at this budget: no floor (a finding, not a usable agent)"}


#: the paper's table of each scenario
PAPER_TABLE = {"CA1": "table2", "CA2": "table3", "CA3": "table4"}
