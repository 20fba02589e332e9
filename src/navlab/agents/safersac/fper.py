"""Four-buffer Prioritized Experience Replay (FPER) as a Stable-Baselines3 ``ReplayBuffer`` subclass.

The paper's four buffers (section "Four-buffer Prioritized Experience Replay"):

=========  ==========  ======================================================================
buffer     capacity    what goes in
=========  ==========  ======================================================================
main       C           every transition
obstacle   C/4         ``d_min < θ_obs`` or a collision (``θ_obs = 8 m``)
success    C/8         every transition of an episode that reaches the goal; transitions are
                       *staged per env* until that env's episode ends and kept only on success
precision  C/8         ``d_goal < θ_prec`` without a collision (``θ_prec = 10 m``)
=========  ==========  ======================================================================

Each buffer is a proportional prioritized replay (Schaul et al. 2015) over its own sum tree:
``P(i) = p_i^α / Σ_k p_k^α`` with ``p_i = |δ_i| + ε`` and new transitions at the buffer's maximum
priority. Choices the paper leaves open (documented in ``docs/ch06.md``):

* batch split ``fractions = (0.5, 0.25, 0.125, 0.125)`` (main, obstacle, success, precision), proportional
  to the capacities; a buffer that is still empty gives its share to the main buffer;
* ``α = 0.6``, ``β`` from 0.4 annealed to 1 by the algorithm (:attr:`beta`), ``ε = 1e-6`` (Schaul's values);
* importance weights ``w_i = (N_b · P_b(i))^-β`` are computed inside the buffer ``b`` a sample came from and
  normalised by the largest weight in the batch. The deliberate over-representation of the special
  buffers is **not** corrected (that is the point of the design);
* a transition can sit in several buffers; a priority update touches only the copy that was sampled.

The membership tests read ``infos`` (keys configurable in ``info_keys``): ``d_min`` (m, clearance to the
nearest obstacle), ``collision`` (bool), ``d_goal`` (m) and ``is_success`` (bool, SB3's key, at episode end).

:meth:`sample` returns :class:`PrioritizedReplayBufferSamples`: SB3 2.9's ``ReplayBufferSamples`` fields
(``observations, actions, next_observations, dones, rewards, discounts``) plus ``weights`` (torch, ``(B, 1)``),
``buffer_ids`` and ``indices`` (numpy, ``(B,)``) for :meth:`update_priorities`. Stock SB3 algorithms read only
the standard fields, so the buffer also works (uniform loss, no priority updates) under plain ``SAC``.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize

__all__ = ["BUFFER_NAMES", "SumTree", "PrioritizedReplayBufferSamples", "FPERReplayBuffer", "PERReplayBuffer"]

BUFFER_NAMES: tuple[str, ...] = ("main", "obstacle", "success", "precision")
DEFAULT_INFO_KEYS = {"d_min": "d_min", "collision": "collision", "d_goal": "d_goal", "success": "is_success"}


class PrioritizedReplayBufferSamples(NamedTuple):
    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None
    weights: th.Tensor
    buffer_ids: np.ndarray
    indices: np.ndarray


class SumTree:
    """Array-based binary sum tree over ``capacity`` leaves with vectorised update and prefix search."""

    def __init__(self, capacity: int):
        if capacity < 1:
            raise ValueError(f"SumTree capacity must be >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.n_leaves = 1 << max(int(capacity - 1).bit_length(), 0)
        self.tree = np.zeros(2 * self.n_leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        return float(self.tree[1])

    def leaves(self, idx: np.ndarray) -> np.ndarray:
        return self.tree[np.asarray(idx) + self.n_leaves]

    def update(self, idx: np.ndarray, values: np.ndarray) -> None:
        idx = np.asarray(idx, dtype=np.int64).ravel()
        if idx.size == 0:
            return
        node = idx + self.n_leaves
        self.tree[node] = np.asarray(values, dtype=np.float64).ravel()  # duplicates: last write wins
        node = np.unique(node // 2)
        while node.size and node[0] >= 1:
            self.tree[node] = self.tree[2 * node] + self.tree[2 * node + 1]
            if node[0] == 1:
                break
            node = np.unique(node // 2)

    def find(self, mass: np.ndarray, size: int) -> np.ndarray:
        """Leaf index whose prefix-sum interval contains each ``mass`` value (restricted to ``< size``)."""
        node = np.ones(len(mass), dtype=np.int64)
        v = np.asarray(mass, dtype=np.float64).copy()
        while node[0] < self.n_leaves:
            left = 2 * node
            lv = self.tree[left]
            right = v >= lv
            v = np.where(right, v - lv, v)
            node = np.where(right, left + 1, left)
        return np.minimum(node - self.n_leaves, size - 1)


class _Store:
    """One prioritized ring buffer of flat transitions."""

    def __init__(self, capacity: int, obs_shape: tuple, obs_dtype: Any, action_dim: int, action_dtype: Any,
                 arrays: dict[str, np.ndarray] | None = None):
        self.capacity = int(capacity)
        if arrays is None:
            arrays = {
                "obs": np.zeros((self.capacity, *obs_shape), dtype=obs_dtype),
                "next_obs": np.zeros((self.capacity, *obs_shape), dtype=obs_dtype),
                "actions": np.zeros((self.capacity, action_dim), dtype=action_dtype),
                "rewards": np.zeros((self.capacity,), dtype=np.float32),
                "dones": np.zeros((self.capacity,), dtype=np.float32),
            }
        self.a = arrays
        self.tree = SumTree(self.capacity)
        self.max_priority = 1.0
        self.ptr = 0
        self.size = 0
        self.added = 0  # total transitions ever added (for the notebook's fill figures)

    def add(self, obs: np.ndarray, next_obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
            dones: np.ndarray, alpha: float) -> None:
        k = len(obs)
        if k == 0:
            return
        if k > self.capacity:  # keep the most recent ones
            obs, next_obs, actions, rewards, dones = (x[-self.capacity:] for x in (obs, next_obs, actions, rewards, dones))
            k = self.capacity
        idx = (self.ptr + np.arange(k)) % self.capacity
        self.a["obs"][idx] = obs
        self.a["next_obs"][idx] = next_obs
        self.a["actions"][idx] = actions
        self.a["rewards"][idx] = rewards
        self.a["dones"][idx] = dones
        self.tree.update(idx, np.full(k, self.max_priority ** alpha))
        self.ptr = int((self.ptr + k) % self.capacity)
        self.size = min(self.size + k, self.capacity)
        self.added += k

    def sample(self, n: int, beta: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Stratified proportional sampling; returns ``(indices, unnormalised importance weights)``."""
        total = self.tree.total
        seg = total / n
        mass = (np.arange(n) + rng.random(n)) * seg
        mass = np.minimum(mass, np.nextafter(total, 0.0))
        idx = self.tree.find(mass, self.size)
        p = self.tree.leaves(idx) / total
        p = np.where(p > 0, p, 1.0 / self.size)  # guard against float round-off reaching an empty leaf
        w = (self.size * p) ** (-beta)
        return idx, w


class FPERReplayBuffer(ReplayBuffer):
    """Four-buffer prioritized replay (see module docstring). Pass as ``replay_buffer_class``.

    Args (beyond SB3's ``ReplayBuffer``):
        theta_obs: obstacle-buffer distance threshold θ_obs (m).
        theta_prec: precision-buffer goal-distance threshold θ_prec (m).
        fractions: batch share of (main, obstacle, success, precision); must sum to 1.
        alpha, beta, eps: PER exponent, importance-sampling exponent (the algorithm may anneal
            :attr:`beta`), priority offset.
        info_keys: names of the ``infos`` entries read (keys ``d_min, collision, d_goal, success``).
        seed: seed of the buffer's own sampling generator.
    """

    capacity_fractions: tuple[float, ...] = (1.0, 1 / 4, 1 / 8, 1 / 8)

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        *,
        theta_obs: float = 8.0,
        theta_prec: float = 10.0,
        fractions: Sequence[float] = (0.5, 0.25, 0.125, 0.125),
        alpha: float = 0.6,
        beta: float = 0.4,
        eps: float = 1e-6,
        info_keys: dict[str, str] | None = None,
        seed: int | None = None,
    ):
        if optimize_memory_usage:
            raise ValueError("FPERReplayBuffer does not support optimize_memory_usage=True")
        if not isinstance(observation_space, spaces.Box):
            raise TypeError(f"FPERReplayBuffer needs a Box observation space, got {type(observation_space).__name__}")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=n_envs,
                         optimize_memory_usage=False, handle_timeout_termination=handle_timeout_termination)
        fr = np.asarray(fractions, dtype=float)
        if fr.shape != (4,) or np.any(fr < 0) or not np.isclose(fr.sum(), 1.0):
            raise ValueError(f"fractions must be 4 non-negative shares (main, obstacle, success, precision) "
                             f"summing to 1, got {tuple(fractions)}")
        if not 0 <= alpha <= 1 or beta < 0 or eps <= 0:
            raise ValueError(f"need 0 <= alpha <= 1, beta >= 0, eps > 0; got alpha={alpha}, beta={beta}, eps={eps}")
        if theta_obs <= 0 or theta_prec <= 0:
            raise ValueError(f"theta_obs and theta_prec must be > 0 m, got {theta_obs}, {theta_prec}")
        self.theta_obs, self.theta_prec = float(theta_obs), float(theta_prec)
        self.fractions = fr
        self.alpha, self.beta, self.eps = float(alpha), float(beta), float(eps)
        self.info_keys = {**DEFAULT_INFO_KEYS, **(info_keys or {})}
        self.rng = np.random.default_rng(seed)
        flat = self.buffer_size * self.n_envs
        main_arrays = self._main_views()  # the main buffer reuses SB3's arrays (views): nothing allocated twice
        odt, adt = observation_space.dtype, self._maybe_cast_dtype(action_space.dtype)
        self.stores: list[_Store | None] = [_Store(flat, self.obs_shape, odt, self.action_dim, adt, main_arrays)]
        for name, cf, f in zip(BUFFER_NAMES[1:], self.capacity_fractions[1:], fr[1:]):
            cap = max(int(flat * cf), 1)
            self.stores.append(_Store(cap, self.obs_shape, odt, self.action_dim, adt) if f > 0 else None)
        self._staged: list[list[tuple[np.ndarray, ...]]] = [[] for _ in range(self.n_envs)]

    # ------------------------------------------------------------------ pickling (save_replay_buffer)
    def _main_views(self) -> dict[str, np.ndarray]:
        flat = self.buffer_size * self.n_envs
        return {"obs": self.observations.reshape(flat, *self.obs_shape),
                "next_obs": self.next_observations.reshape(flat, *self.obs_shape),
                "actions": self.actions.reshape(flat, self.action_dim),
                "rewards": self.rewards.reshape(flat), "dones": self.dones.reshape(flat)}

    def __getstate__(self) -> dict[str, Any]:
        # the main store's arrays are views of SB3's; pickle would write them twice and unpickle them as
        # copies that no longer share memory, so they are left out and made views again on load
        state = self.__dict__.copy()
        main = self.stores[0]
        stores = list(self.stores)
        stores[0] = _Store.__new__(_Store)
        stores[0].__dict__.update({k: v for k, v in main.__dict__.items() if k != "a"})
        state["stores"] = stores
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.stores[0].a = self._main_views()

    def clear_staged(self) -> None:
        """Drop the transitions staged for the success buffer (an episode cut short, e.g. by a resume)."""
        self._staged = [[] for _ in range(self.n_envs)]

    # ------------------------------------------------------------------ storing
    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray, reward: np.ndarray,
            done: np.ndarray, infos: list[dict[str, Any]]) -> None:
        obs = np.array(obs).reshape((self.n_envs, *self.obs_shape))
        next_obs = np.array(next_obs).reshape((self.n_envs, *self.obs_shape))
        action = np.array(action).reshape((self.n_envs, self.action_dim))
        reward = np.asarray(reward, dtype=np.float32).reshape(self.n_envs)
        done = np.asarray(done, dtype=np.float32).reshape(self.n_envs)
        timeout = np.array([info.get("TimeLimit.truncated", False) for info in infos], dtype=np.float32)
        # SB3 stores dones and timeouts and combines them when sampling; we store the combination
        done_eff = done * (1 - timeout) if self.handle_timeout_termination else done
        self.stores[0].add(obs, next_obs, action, reward, done_eff, self.alpha)  # main: everything
        self.pos = self.stores[0].ptr // self.n_envs
        self.full = self.stores[0].size == self.stores[0].capacity
        k = self.info_keys
        for e, info in enumerate(infos):
            tr = (obs[e:e + 1], next_obs[e:e + 1], action[e:e + 1], reward[e:e + 1], done_eff[e:e + 1])
            collision = bool(info.get(k["collision"], False))
            d_min = float(info.get(k["d_min"], np.inf))
            d_goal = float(info.get(k["d_goal"], np.inf))
            if self.stores[1] is not None and (d_min < self.theta_obs or collision):
                self.stores[1].add(*tr, self.alpha)
            if self.stores[3] is not None and d_goal < self.theta_prec and not collision:
                self.stores[3].add(*tr, self.alpha)
            if self.stores[2] is not None:
                self._staged[e].append(tuple(np.copy(x) for x in tr))
                if done[e]:  # episode over (terminated or truncated): keep it only if the goal was reached
                    if bool(info.get(k["success"], False)):
                        parts = list(zip(*self._staged[e]))
                        self.stores[2].add(*(np.concatenate(p) for p in parts), self.alpha)
                    self._staged[e] = []

    def size(self) -> int:  # SB3 counts per-env slots
        return self.stores[0].size // self.n_envs

    def buffer_sizes(self) -> dict[str, int]:
        """Number of transitions held by each buffer (0 for a disabled one)."""
        return {n: (s.size if s is not None else 0) for n, s in zip(BUFFER_NAMES, self.stores)}

    def buffer_capacities(self) -> dict[str, int]:
        return {n: (s.capacity if s is not None else 0) for n, s in zip(BUFFER_NAMES, self.stores)}

    def staged_sizes(self) -> list[int]:
        """Transitions of the running episode of each env, waiting to learn whether it succeeds."""
        return [len(s) for s in self._staged]

    def reset(self) -> None:
        super().reset()
        for s in self.stores:
            if s is not None:
                s.ptr = s.size = s.added = 0
                s.tree.tree[:] = 0
                s.max_priority = 1.0
        self._staged = [[] for _ in range(self.n_envs)]

    # ------------------------------------------------------------------ sampling
    def batch_split(self, batch_size: int) -> np.ndarray:
        """How many samples each buffer contributes; empty buffers give their share to main."""
        counts = np.zeros(4, dtype=int)
        for b in range(1, 4):
            s = self.stores[b]
            if s is not None and s.size > 0:
                counts[b] = int(np.floor(self.fractions[b] * batch_size))
        counts[0] = batch_size - counts[1:].sum()
        return counts

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> PrioritizedReplayBufferSamples:
        if self.stores[0].size == 0:
            raise RuntimeError("cannot sample from an empty FPERReplayBuffer")
        ids, idxs, ws = [], [], []
        for b, n in enumerate(self.batch_split(batch_size)):
            if n == 0:
                continue
            i, w = self.stores[b].sample(int(n), self.beta, self.rng)
            ids.append(np.full(len(i), b)), idxs.append(i), ws.append(w)
        buffer_ids, indices, w = np.concatenate(ids), np.concatenate(idxs), np.concatenate(ws)
        w = w / w.max()
        cols = {key: np.empty((batch_size, *arr.shape[1:]), dtype=arr.dtype) for key, arr in self.stores[0].a.items()}
        for b in np.unique(buffer_ids):
            m = buffer_ids == b
            for key in cols:
                cols[key][m] = self.stores[b].a[key][indices[m]]
        return PrioritizedReplayBufferSamples(
            observations=self.to_torch(self._normalize_obs(cols["obs"], env)),
            actions=self.to_torch(cols["actions"]),
            next_observations=self.to_torch(self._normalize_obs(cols["next_obs"], env)),
            dones=self.to_torch(cols["dones"].reshape(-1, 1)),
            rewards=self.to_torch(self._normalize_reward(cols["rewards"].reshape(-1, 1), env)),
            discounts=None,
            weights=self.to_torch(w.astype(np.float32).reshape(-1, 1)),
            buffer_ids=buffer_ids,
            indices=indices,
        )

    def update_priorities(self, buffer_ids: np.ndarray, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """Set ``p_i = |δ_i| + ε`` for the sampled copies (``buffer_ids``, ``indices`` from :meth:`sample`)."""
        td = np.abs(np.asarray(td_errors, dtype=np.float64).ravel())
        if not (len(td) == len(buffer_ids) == len(indices)):
            raise ValueError("update_priorities: buffer_ids, indices and td_errors must have equal lengths")
        if np.any(~np.isfinite(td)):
            raise ValueError("update_priorities: TD errors must be finite")
        p = td + self.eps
        for b in np.unique(buffer_ids):
            m = buffer_ids == b
            store = self.stores[int(b)]
            store.tree.update(indices[m], p[m] ** self.alpha)
            store.max_priority = max(store.max_priority, float(p[m].max()))

    def priorities(self, buffer: str = "main") -> np.ndarray:
        """Current priorities ``p_i`` (not raised to α) of the filled part of one buffer."""
        s = self.stores[BUFFER_NAMES.index(buffer)]
        if s is None or s.size == 0:
            return np.zeros(0)
        return s.tree.leaves(np.arange(s.size)) ** (1.0 / self.alpha if self.alpha > 0 else 1.0)


class PERReplayBuffer(FPERReplayBuffer):
    """Standard single-buffer proportional PER (Schaul et al. 2015): the "w/o FPER" ablation."""

    def __init__(self, buffer_size: int, observation_space: spaces.Space, action_space: spaces.Space,
                 device: th.device | str = "auto", n_envs: int = 1, optimize_memory_usage: bool = False,
                 handle_timeout_termination: bool = True, **kwargs: Any):
        kwargs["fractions"] = (1.0, 0.0, 0.0, 0.0)
        super().__init__(buffer_size, observation_space, action_space, device, n_envs, optimize_memory_usage,
                         handle_timeout_termination, **kwargs)
