"""SaferSAC (SB3 SAC subclass): ray-mapped actions are executed and stored, FPER priorities move, save/load."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC

from navlab.agents.safersac.algorithm import AASPConfig, LossRecorder, SaferSAC
from navlab.agents.safersac.fper import FPERReplayBuffer, PERReplayBuffer

th.set_num_threads(1)
WB = math.pi / 6
RANGE = 20.0
ANGLES = tuple(np.linspace(-np.pi / 2, np.pi / 2, 4, endpoint=False) + np.pi / 8)


class ToyLidarEnv(gym.Env):
    """obs = [progress, 4 LiDAR sectors / 20 m]; close obstacles appear at random; short episodes."""

    def __init__(self, omega_limit=2 * WB, normalised=True):  # [-1, 1]^3 = the AASP envelope by default
        self.observation_space = spaces.Box(0.0, 1.0, (5,), np.float32)
        self.lo, self.hi = np.array([0.5, -2.0, -omega_limit]), np.array([5.0, 2.0, omega_limit])
        self.normalised = normalised
        self.action_space = (spaces.Box(-1, 1, (3,), np.float32) if normalised
                             else spaces.Box(self.lo.astype(np.float32), self.hi.astype(np.float32)))
        self.executed = []

    def _obs(self):
        self.lidar = np.where(self.np_random.random(4) < 0.4, self.np_random.uniform(3, 7, 4), RANGE)
        return np.concatenate([[self.t / 10], self.lidar / RANGE]).astype(np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        action = np.asarray(action, float)
        if self.normalised:
            action = self.lo + 0.5 * (action + 1) * (self.hi - self.lo)  # physical command
        self.executed.append((self.lidar.min(), action.copy()))
        self.t += 1
        d_min = float(self.lidar.min())
        reward = float(action[0] / 5.0 - abs(action[2]))
        done = self.t >= 10
        info = dict(d_min=d_min, collision=False, d_goal=10.0 - self.t, is_success=done)
        return self._obs(), reward, done, False, info


def cfg(**kw):
    return AASPConfig(lidar_start=1, lidar_stop=5, lidar_range=RANGE, lidar_angles=ANGLES, dt=0.5, **kw)


def make(seed=0, **kw):
    env = ToyLidarEnv()
    model = SaferSAC("MlpPolicy", env, aasp=cfg(), learning_starts=40, batch_size=32, buffer_size=1000,
                     policy_kwargs=dict(net_arch=[32, 32]), seed=seed, device="cpu", **kw)
    return env, model


def test_executed_and_stored_actions_lie_in_the_aasp_box():
    env, model = make()
    rec = LossRecorder()
    model.learn(160, callback=rec)
    close = [(d, a) for d, a in env.executed if d < 8.0]
    far = [(d, a) for d, a in env.executed if d >= 8.0]
    assert len(close) > 20 and len(far) > 5
    # warm-up and policy actions alike: v <= 2.5 m/s near obstacles, and the yaw box is widened to ±π/3
    assert max(a[0] for _, a in close) <= 2.5 + 1e-5
    assert max(abs(a[2]) for _, a in close) > WB + 1e-3  # some near-obstacle commands use the widened box
    assert max(a[0] for _, a in far) > 2.5  # far from obstacles the base box is used
    buf = model.replay_buffer
    assert isinstance(buf, FPERReplayBuffer)
    sizes = buf.buffer_sizes()
    assert sizes["obstacle"] > 20 and sizes["success"] > 0 and sizes["precision"] > 0
    # stored (normalised) v of obstacle-buffer transitions maps back to <= 2.5 m/s
    ob = buf.stores[1]
    v_phys = 0.5 + 0.5 * (ob.a["actions"][: ob.size, 0] + 1) * 4.5
    assert np.all(v_phys <= 2.5 + 1e-4)
    # priorities were updated from TD errors: no longer all equal to the initial 1.0
    assert np.ptp(buf.priorities("main")) > 1e-3
    assert len(rec.history) > 10 and np.isfinite([h[1] for h in rec.history]).all()
    assert 0.4 < buf.beta <= 1.0


def test_predict_maps_and_torch_map_agrees():
    env, model = make()
    obs_far = np.array([0.1, 1, 1, 1, 1], np.float32)
    obs_near = np.array([0.1, 4 / RANGE, 1, 1, 1], np.float32)  # obstacle on the left: right freer -> ω_max widened
    # the actor's u ∈ [-1, 1]^3 is read in the base box A: v = 0.5 + (u+1)/2·4.5, ω = u·π/6
    env_phys = lambda a: env.lo + 0.5 * (a + 1) * (env.hi - env.lo)  # noqa: E731
    u_far = SAC.predict(model, obs_far, deterministic=True)[0]
    a_far = env_phys(model.predict(obs_far, deterministic=True)[0])
    assert a_far[0] == pytest.approx(0.5 + (u_far[0] + 1) / 2 * 4.5, rel=1e-5)
    assert a_far[2] == pytest.approx(u_far[2] * WB, rel=1e-5, abs=1e-7)  # base box far from obstacles
    u = SAC.predict(model, obs_near, deterministic=True)[0]
    a_near = env_phys(model.predict(obs_near, deterministic=True)[0])
    v_base, w_base = 0.5 + (u[0] + 1) / 2 * 4.5, u[2] * WB
    assert a_near[0] == pytest.approx(0.5 + (v_base - 0.5) * 2.0 / 4.5, rel=1e-5)  # [0.5, 5] -> [0.5, 2.5]
    assert a_near[2] == pytest.approx(WB / 2 + w_base * 1.5, rel=1e-5)  # [-π/6, π/3]: centre π/12, scale 1.5
    assert a_near[1] == pytest.approx(u[1] * 2.0, rel=1e-5, abs=1e-7)  # v_z is not mapped
    uu = np.random.default_rng(0).uniform(-1, 1, (6, 3)).astype(np.float32)
    obs = np.stack([obs_far, obs_near] * 3)
    np_m = model._map_u(obs, uu)
    th_m = model._map_u_torch(th.as_tensor(obs), th.as_tensor(uu)).numpy()
    assert np.allclose(np_m, th_m, atol=1e-6)


def test_env_must_cover_the_envelope():
    with pytest.raises(ValueError, match="envelope"):
        SaferSAC("MlpPolicy", ToyLidarEnv(normalised=False), aasp=cfg(), device="cpu")


def test_save_load_roundtrip(tmp_path):
    env, model = make()
    model.learn(60)
    model.save(tmp_path / "m.zip")
    loaded = SaferSAC.load(tmp_path / "m.zip", device="cpu")
    assert loaded.aasp == model.aasp
    obs = np.array([0.1, 3 / RANGE, 1, 0.2, 1], np.float32)
    assert np.allclose(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])


def test_ablations_run():
    env, model = make(replay_buffer_class=PERReplayBuffer)  # w/o FPER
    model.learn(60)
    assert model.replay_buffer.buffer_sizes()["obstacle"] == 0
    env = ToyLidarEnv(omega_limit=WB)  # w/o AASP: the fixed base box
    noaasp = SaferSAC("MlpPolicy", env, aasp=None, learning_starts=20, batch_size=16, buffer_size=500,
                      policy_kwargs=dict(net_arch=[16]), seed=1, device="cpu")
    noaasp.learn(50)
    assert max(a[0] for d, a in env.executed if d < 8.0) > 2.5  # no adaptation without AASP
    # stock SB3 SAC accepts the FPER buffer too (uniform loss; it just ignores the extra fields)
    sac = SAC("MlpPolicy", ToyLidarEnv(), replay_buffer_class=FPERReplayBuffer, learning_starts=20,
              batch_size=16, buffer_size=500, policy_kwargs=dict(net_arch=[16]), seed=1, device="cpu")
    sac.learn(40)


def test_same_seed_same_result():
    outs = []
    for _ in range(2):
        env, model = make(seed=3)
        model.learn(80)
        outs.append(model.predict(np.array([0.1, 0.2, 1, 1, 0.3], np.float32), deterministic=True)[0])
    assert np.allclose(outs[0], outs[1])
