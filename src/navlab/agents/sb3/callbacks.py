"""SB3 callbacks shared by the chapters.

* :class:`TqdmCallback` — a tqdm progress bar over training timesteps (SB3's own bar needs ``rich``);
* :class:`BestCheckpointCallback` — every ``every`` timesteps, score the current policy with a
  function the chapter gives (on fixed *validation* episodes, never the test ones), keep the best
  policy weights, restore them at the end, and record the score history (``history``) that
  pretrained records keep as ``eval_history`` for training-curve figures;
* :class:`EpisodeRecorder` — ``(timestep, return, outcome)`` of every training episode (Monitor's info);
* :class:`LossRecorder` — the actor and critic losses of every update that changed the actor (Fig. 6's
  loss curves in ch06), for SB3 ``SAC``, ``TD3`` and subclasses;
* :class:`ProbeRecorder` — every ``every`` timesteps a chapter's probe of an off-policy model (ch02: the TD
  loss and max Q on a fixed replay batch), and a copy of the weights at one timestep (restored at the end).
"""

from __future__ import annotations

import copy
from typing import Any, Callable

import numpy as np

from stable_baselines3.common.callbacks import BaseCallback

Score = tuple[float, ...]


class TqdmCallback(BaseCallback):
    """A tqdm bar over ``total`` training timesteps.

    Args:
        total: the timesteps ``learn`` will run.
        desc: the bar's label.
        enabled: ``False`` hides the bar (CI, ``--no-progress``).
    """

    def __init__(self, total: int, desc: str = "training", enabled: bool = True):
        super().__init__()
        self.total, self.desc, self.enabled = int(total), desc, enabled

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=self.total, desc=self.desc, disable=not self.enabled, leave=False)

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


class BestCheckpointCallback(BaseCallback):
    """Keep the policy weights that score best on validation episodes, and restore them at the end.

    Args:
        score_fn: ``score_fn(model) -> tuple`` of numbers, compared lexicographically (higher is
            better), e.g. ``(starts that reach the goal, mean return)``.
        every: score every so many timesteps (and once more at the end).
        restore_best: ``False`` only records the history (the final weights are kept, as a study
            that does no checkpoint selection trains).

    Attributes:
        history: ``[(timestep, *score), ...]`` — one entry per evaluation.
        best_score: the best score seen.
    """

    def __init__(self, score_fn: Callable[[Any], Score], every: int, restore_best: bool = True):
        super().__init__()
        if every < 1:
            raise ValueError(f"every must be at least 1 timestep, got {every}")
        self.score_fn, self.every, self.restore_best = score_fn, int(every), restore_best
        self.history: list[tuple[float, ...]] = []
        self.best_score: Score | None = None
        self._best_state: dict | None = None
        self._last_eval = 0

    def _evaluate(self) -> None:
        score = tuple(float(x) for x in self.score_fn(self.model))
        if self.history and self.history[-1][0] == self.num_timesteps:
            # the end-of-training score at the step of the last evaluation: the policy has been
            # updated since (an on-policy update follows the rollout), so the newer score replaces it
            self.history.pop()
        self.history.append((int(self.num_timesteps), *score))
        if self.best_score is None or score > self.best_score:
            self.best_score = score
            if self.restore_best:
                self._best_state = copy.deepcopy(self.model.policy.state_dict())

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last_eval >= self.every:
            self._last_eval = self.num_timesteps
            self._evaluate()
        return True

    def _on_training_end(self) -> None:
        self._evaluate()
        if self._best_state is not None:
            self.model.policy.load_state_dict(self._best_state)


class EpisodeRecorder(BaseCallback):
    """Collects ``(timestep, return, outcome)`` of every training episode.

    Reads the ``episode`` entry SB3's ``Monitor`` puts in ``info`` at an episode's end, and the env's own
    ``info["outcome"]`` (``"None"`` for an env that gives none). ``episodes`` is the list of rows.
    """

    def __init__(self) -> None:
        super().__init__()
        self.episodes: list[tuple[int, float, str]] = []

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
            if "episode" in info:
                self.episodes.append((int(self.num_timesteps), float(info["episode"]["r"]), str(info.get("outcome"))))
        return True


class LossRecorder(BaseCallback):
    """Records ``train/actor_loss`` (and the critic loss) after every update that updated the actor.

    Works for SB3 ``SAC``, ``TD3`` and subclasses (it reads the logger's pending values). SB3's logger keeps
    the last value of a key until it is dumped, so after a TD3 update that skipped the actor (the delayed
    policy update, ``policy_delay``) ``train/actor_loss`` still holds the previous update's value; such
    updates are not recorded (with one gradient step per env step TD3 updates its actor when
    ``_n_updates % policy_delay == 0``). Recording the stale copies would make half of TD3's step-to-step
    changes exactly 0 and its loss look smoother than it is.

    ``history`` is a list of ``(num_timesteps, actor_loss, critic_loss)``.
    """

    def __init__(self) -> None:
        super().__init__()
        self.history: list[tuple[int, float, float]] = []
        self._last_n_updates = -1

    def _actor_updated(self, n_updates: int) -> bool:
        delay = int(getattr(self.model, "policy_delay", 1) or 1)
        return delay == 1 or n_updates % delay == 0

    def _record(self) -> None:
        n = getattr(self.model, "_n_updates", 0)
        vals = self.model.logger.name_to_value
        if n != self._last_n_updates and "train/actor_loss" in vals:
            self._last_n_updates = n
            if self._actor_updated(n):
                self.history.append((int(self.num_timesteps), float(vals["train/actor_loss"]),
                                     float(vals.get("train/critic_loss", np.nan))))

    def _on_step(self) -> bool:
        self._record()
        return True

    def _on_training_end(self) -> None:
        # the update after the last step of a learn() call: SB3 starts a new logger at the next call
        self._record()


class ProbeRecorder(BaseCallback):
    """Every ``every`` timesteps: ``probe(model, t)`` recorded as ``(t, *values)``; at ``keep_at`` a copy of
    the policy weights.

    Args:
        probe: ``probe(model, timestep) -> tuple of floats`` (e.g. ch02's TD loss and mean max Q on a replay
            batch drawn with seed ``timestep``); called only once the replay buffer holds more than
            ``model.learning_starts`` transitions (an off-policy model).
        every: probe at timesteps that are multiples of ``every``.
        keep_at: the timestep whose policy weights are copied into ``kept`` (``None``: none).
        desc, progress: a tqdm bar over the ``total_timesteps`` of the ``learn`` call (``progress=False`` hides it).
        restore: load ``kept`` back into the policy when training ends (``False``: a run trained in chunks
            restores them once, at its end).

    ``history`` is the list of ``(timestep, *probe values)``; ``kept`` the state dict or ``None``.
    """

    def __init__(self, probe: Callable[[Any, int], tuple[float, ...]], every: int, keep_at: int | None = None,
                 desc: str = "training", progress: bool = False, restore: bool = True) -> None:
        super().__init__()
        self.probe, self.every, self.keep_at = probe, int(every), keep_at
        self.desc, self.progress, self.restore = desc, progress, restore
        self.history: list[tuple[float, ...]] = []
        self.kept: dict | None = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=self.locals.get("total_timesteps", 0), desc=self.desc, disable=not self.progress,
                        leave=False)

    def _on_step(self) -> bool:
        self.bar.update(1)
        t = self.num_timesteps
        if t % self.every == 0 and self.model.replay_buffer.size() > self.model.learning_starts:
            self.history.append((t, *self.probe(self.model, t)))
        if t == self.keep_at:
            self.kept = copy.deepcopy(self.model.policy.state_dict())
        return True

    def _on_training_end(self) -> None:
        self.bar.close()
        if self.kept is not None and self.restore:
            self.model.policy.load_state_dict(self.kept)
