"""SB3 callbacks shared by the chapters.

* :class:`TqdmCallback` — a tqdm progress bar over training timesteps (SB3's own bar needs ``rich``);
* :class:`BestCheckpointCallback` — every ``every`` timesteps, score the current policy with a
  function the chapter gives (on fixed *validation* episodes, never the test ones), keep the best
  policy weights, restore them at the end, and record the score history (``history``) that
  pretrained records keep as ``eval_history`` for training-curve figures.
"""

from __future__ import annotations

import copy
from typing import Any, Callable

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
