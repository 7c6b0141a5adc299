"""The Gymnasium env: checker, determinism, limits, oracle."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim


@pytest.fixture(scope="module")
def env():
    e = gym.make(sim.ENV_ID, render_mode="rgb_array")
    yield e
    e.close()


def test_registered_and_passes_the_checker(env):
    check_env(env.unwrapped)  # warnings are errors in this suite


def test_same_seed_same_episode(env):
    def run(seed):
        obs, info = env.reset(seed=seed)
        frames, infos = [obs["image"]], [info["lambda_px"]]
        rng = np.random.default_rng(0)
        for _ in range(3):
            obs, r, *_ , info = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape)
                                         .astype(np.float32))
            frames.append(obs["image"])
            infos.append((r, info["lambda_px"], float(obs["qpos"].sum())))
        return frames, infos

    a, b, c = run(11), run(11), run(12)
    assert all(np.array_equal(x, y) for x, y in zip(a[0], b[0], strict=True)) and a[1] == b[1]
    assert not np.array_equal(a[0][0], c[0][0])


def test_episode_without_images_is_the_same_episode(env):
    """``images=False`` skips the camera image only: the same states, ranges and labels."""
    def run(images):
        obs, info = env.reset(seed=22, options={"images": images, "set": "B"})
        rows = [(obs["qpos"].copy(), obs["range"].copy(), info["theta_deg"], info["lambda_px"],
                 info["has_wire"])]
        rng = np.random.default_rng(3)
        for _ in range(5):
            obs, r, *_, info = env.step(rng.uniform(-0.5, 0.5, env.action_space.shape)
                                        .astype(np.float32))
            rows.append((obs["qpos"].copy(), obs["range"].copy(), info["theta_deg"],
                         info["lambda_px"], info["has_wire"], r))
        return rows, obs["image"]

    with_images, image = run(True)
    without, black = run(False)
    assert image.any() and not black.any()
    assert black.shape == image.shape and env.observation_space["image"].contains(black)
    for a, b in zip(with_images, without, strict=True):
        assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert with_images[0][4] == 1  # the wire is in view: the labels were compared, not blanks


def test_observations_in_space_and_limits_kept(env):
    obs, info = env.reset(seed=5)
    m = env.unwrapped._maker.scene.model
    d = env.unwrapped._maker.scene.data
    qadr = env.unwrapped._qadr
    lo, hi = env.unwrapped._lo, env.unwrapped._hi
    for _ in range(10):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert np.all(d.qpos[qadr] >= lo - 1e-3) and np.all(d.qpos[qadr] <= hi + 1e-3)
        assert np.isfinite(r) and set(info["reward_terms"]) == {"align", "approach", "success"}
        if term or trunc:
            break
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    assert m.opt.timestep == pytest.approx(0.002)


def test_oracle_matches_the_start(env):
    starts = []
    for seed in range(6):
        _, info = env.reset(seed=seed)
        starts.append((info["has_wire"], info["theta_deg"], info["lambda_px"], info["depth_m"]))
        if info["has_wire"]:
            assert abs(info["theta_deg"]) <= 36 and 0.11 <= info["depth_m"] <= 0.31
    assert len(set(starts)) == 6  # randomised per episode


def test_bad_action_is_an_error(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(env.action_space.shape, np.nan, np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.zeros(2, np.float32))


def test_no_mujoco_warnings_over_one_second(env):
    env.reset(seed=9)
    for _ in range(20):
        env.step(np.zeros(env.action_space.shape, np.float32))
    d = env.unwrapped._maker.scene.data
    assert all(w.number == 0 for w in d.warning)
    assert mujoco.mj_version() > 0
