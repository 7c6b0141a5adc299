"""The Gymnasium env: checker, determinism, limits, oracle."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim
from controller.arm import ArmModel
from sim.env import CONTROL_HZ, HOLD_S, SUCCESS_BONUS
from sim.scene import ARM_PREFIX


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


@pytest.mark.parametrize("images", [True, False])
def test_work_handed_to_the_next_step_runs_once_while_it_draws(env, images):
    e = env.unwrapped
    zero = np.zeros(env.action_space.shape, np.float32)
    e.reset(seed=31, options={"images": images})
    ref = [e.step(zero)[0]["image"] for _ in range(2)]
    calls = []

    def work():  # in the step, before its frame is in: the reset's frame is the env's last
        calls.append(e._image is reset_image)

    e.reset(seed=31, options={"images": images})
    reset_image = e._image
    e.run_while_drawing(work)
    first = e.step(zero)[0]["image"]
    second = e.step(zero)[0]["image"]
    assert calls == [True]  # once, in the next step only
    # the same frames with the work in the step as without
    assert np.array_equal(first, ref[0]) and np.array_equal(second, ref[1])
    e.run_while_drawing(work)
    e.reset(seed=31, options={"images": images})  # a new episode drops what was pending
    e.step(zero)
    assert calls == [True]


def test_an_error_in_work_handed_to_a_step_leaves_the_env_usable(env):
    e = env.unwrapped
    zero = np.zeros(env.action_space.shape, np.float32)

    def broken():
        raise RuntimeError("vision failed")

    e.reset(seed=32)
    e.run_while_drawing(broken)
    with pytest.raises(RuntimeError, match="vision failed"):
        e.step(zero)
    obs, info = e.reset(seed=32)
    assert obs["image"].shape == (240, 320, 3) and e.step(zero)[0]["image"].any()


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


@pytest.mark.parametrize("options, words", [({"sett": "A"}, "unknown reset option(s) ['sett']"),
                                            ({"set": "C"}, "must be one of")])
def test_a_bad_reset_option_is_an_error_not_another_episode(env, options, words):
    # (a good reset first: Gymnasium's env checker breaks if an env's first reset raises)
    env.reset(seed=0, options={"images": False})
    with pytest.raises(ValueError) as exc:
        env.reset(seed=0, options=options)
    assert words in str(exc.value)
    obs, info = env.reset(seed=0, options={"set": "A", "images": False})  # still usable
    assert info["set"] == "A"


def test_a_closed_env_says_so():
    e = gym.make(sim.ENV_ID)
    e.reset(seed=0, options={"images": False})
    e.close()
    e.close()  # twice is harmless
    for call in (lambda: e.reset(seed=0), lambda: e.unwrapped.step(np.zeros(6))):
        with pytest.raises(RuntimeError, match="this env is closed; make a new one"):
            call()


def test_no_mujoco_warnings_over_one_second(env):
    env.reset(seed=9)
    for _ in range(20):
        env.step(np.zeros(env.action_space.shape, np.float32))
    d = env.unwrapped._maker.scene.data
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]


# -- the success and collision rules -------------------------------------------------------------
# The rules are the env's: a grasp is a success once it has held HOLD_S with the clamp closed,
# contact on both jaws and the wire seated; touching an obstacle ends the episode.  Contacts and
# seating are set per case (the env's private _contacts and _seating), the clamp is really closed.

HOLD_STEPS = round(HOLD_S * CONTROL_HZ)  # 10 control steps
GOOD = {"groove_contact": True, "clamp_contact": True, "obstacle_contact": False}


def _clamp_action(env, sign):
    u = env.unwrapped
    names = [u._maker.scene.model.joint(j).name.removeprefix(ARM_PREFIX) for j in u._act_joint]
    a = np.zeros(env.action_space.shape, np.float32)
    a[names.index("clamp")] = sign
    return a


def _closed_clamp(env, seed=3):
    """Reset, then close the clamp in free air (the real physics): the first info with the
    clamp closed."""
    env.reset(seed=seed, options={"images": False})
    close = _clamp_action(env, 1.0)
    for _ in range(40):
        *_, info = env.step(close)
        assert not info["success"]
        if info["clamp_closed"]:
            return info
    raise AssertionError("the clamp did not close in 2 s")


def _fake(monkeypatch, env, contacts=GOOD, seat=(1.0, 1.0)):
    monkeypatch.setattr(env.unwrapped, "_contacts", lambda: dict(contacts))
    monkeypatch.setattr(env.unwrapped, "_seating", lambda: seat)


def test_a_grasp_succeeds_after_holding_for_the_hold_time(env, monkeypatch):
    _closed_clamp(env)
    _fake(monkeypatch, env)
    close = _clamp_action(env, 1.0)
    for k in range(1, HOLD_STEPS + 1):
        _, reward, term, trunc, info = env.step(close)
        assert info["holding_s"] == pytest.approx(k / CONTROL_HZ)
        assert info["success"] == term == (k == HOLD_STEPS), k
        assert info["reward_terms"]["success"] == (SUCCESS_BONUS if k == HOLD_STEPS else 0.0)
        assert not trunc
    assert reward == pytest.approx(sum(info["reward_terms"].values()))


@pytest.mark.parametrize("broken", [
    {"groove_contact": False}, {"clamp_contact": False}, {"seat_mm": 3.5}, {"seat_deg": 3.5},
], ids=["no groove contact", "no clamp contact", "3.5 mm off", "3.5 deg off"])
def test_a_grasp_missing_one_condition_never_succeeds(env, monkeypatch, broken):
    _closed_clamp(env)
    contacts = {**GOOD, **{k: v for k, v in broken.items() if k.endswith("contact")}}
    seat = (broken.get("seat_mm", 1.0), broken.get("seat_deg", 1.0))
    _fake(monkeypatch, env, contacts, seat)
    close = _clamp_action(env, 1.0)
    for _ in range(2 * HOLD_STEPS):
        _, _, term, _, info = env.step(close)
        assert not info["success"] and not term and info["holding_s"] == 0.0


def test_an_open_clamp_is_no_grasp(env, monkeypatch):
    env.reset(seed=3, options={"images": False})
    _fake(monkeypatch, env)
    for _ in range(2 * HOLD_STEPS):
        _, _, term, _, info = env.step(_clamp_action(env, -1.0))
        assert not info["clamp_closed"] and not info["success"] and not term


def test_the_hold_must_be_unbroken(env, monkeypatch):
    _closed_clamp(env)
    close = _clamp_action(env, 1.0)
    _fake(monkeypatch, env)
    for _ in range(HOLD_STEPS - 1):
        *_, info = env.step(close)
    _fake(monkeypatch, env, seat=(3.5, 1.0))  # the wire slips out of the groove for one step
    *_, info = env.step(close)
    assert info["holding_s"] == 0.0
    _fake(monkeypatch, env)
    for k in range(1, HOLD_STEPS + 1):
        _, _, term, _, info = env.step(close)
        assert term == info["success"] == (k == HOLD_STEPS)


def test_touching_an_obstacle_ends_the_episode_without_success(env, monkeypatch):
    env.reset(seed=3, options={"images": False})
    _fake(monkeypatch, env, {**GOOD, "obstacle_contact": True})
    _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert term and not trunc and not info["success"] and info["obstacle_contact"]


def test_a_damper_on_the_gripper_is_a_collision(env):
    env.reset(seed=3, options={"images": False})
    u = env.unwrapped
    sc = u._maker.scene
    *_, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert not info["obstacle_contact"]  # the start is clear
    # the Stockbridge damper's clamp box moved onto the gripper's groove
    sc.model.body_pos[sc.parkable["damper"]] = sc.data.site_xpos[u._groove_site]
    _, _, term, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert info["obstacle_contact"] and term and not info["success"]



def test_the_fittings_beside_the_grasp_point_are_where_their_geoms_are(env):
    """``info["fittings"]``: each obstacle body near the grasp point as the stretch of the
    wire's axis it stands on, in the arm base's frame.  Seed 1015 (set B): a suspension clamp
    0.52 m to one side and its damper 0.54 m to the other, whose weight reaches to 0.20 m of
    the grasp point.  Both ends of each stretch lie on the wire's axis, and every collision
    geom's centre of the body falls inside its stretch."""
    _, info = env.reset(seed=1015, options={"images": False, "set": "B"})
    sc = env.unwrapped._maker.scene
    m, d = sc.model, sc.data
    R, p = d.xmat[sc.arm_base_id].reshape(3, 3), d.xpos[sc.arm_base_id]
    wire = env.unwrapped._wire_geom
    o, u = d.geom_xpos[wire], d.geom_xmat[wire].reshape(3, 3)[:, 2]
    found = {f["body"]: f for f in info["fittings"]}
    assert {"clamp", "damper"} <= set(found)
    for name, f in found.items():
        ends = [R @ np.asarray(e) + p for e in f["ends_base_m"]]
        s = sorted(float((e - o) @ u) for e in ends)
        for e in ends:  # on the wire's axis
            assert np.linalg.norm((e - o) - ((e - o) @ u) * u) < 1e-6
        b = sc.parkable[name]
        for g in np.flatnonzero(m.geom_bodyid == b):
            if m.geom_contype[g] or m.geom_conaffinity[g]:
                assert s[0] < (d.geom_xpos[g] - o) @ u < s[1], (name, m.geom(g).name)
    near = min(abs(float((R @ np.asarray(e) + p - o) @ u)) for e in found["damper"]["ends_base_m"])
    assert near == pytest.approx(0.20, abs=0.01)

# -- the stricter rule: what the rule before it let pass --------------------------------------


def _alternating(first: dict, second: dict):
    """A fake _contacts that answers ``first`` and ``second`` by turns (one call per physics
    step)."""
    calls = {"n": 0}

    def contacts():
        calls["n"] += 1
        return dict(first if calls["n"] % 2 else second)

    return contacts


def test_the_jaws_must_touch_at_the_same_instant(env, monkeypatch):
    # groove and clamp touch by turns, never together: contacts OR-ed over the physics steps of
    # a control step would call that a grasp
    _closed_clamp(env)
    groove_only = {**GOOD, "clamp_contact": False}
    clamp_only = {**GOOD, "groove_contact": False}
    monkeypatch.setattr(env.unwrapped, "_contacts", _alternating(groove_only, clamp_only))
    monkeypatch.setattr(env.unwrapped, "_seating", lambda: (1.0, 1.0))
    close = _clamp_action(env, 1.0)
    for _ in range(2 * HOLD_STEPS):
        _, _, term, _, info = env.step(close)
        assert not info["success"] and not term and info["holding_s"] == 0.0


def test_one_jaw_with_a_touch_of_the_other_is_no_grasp(env, monkeypatch):
    # the groove holds the wire; the clamp's roller touches it on one physics step in 25
    _closed_clamp(env)
    calls = {"n": 0}

    def contacts():
        calls["n"] += 1
        return {**GOOD, "clamp_contact": calls["n"] % 25 == 0}

    monkeypatch.setattr(env.unwrapped, "_contacts", contacts)
    monkeypatch.setattr(env.unwrapped, "_seating", lambda: (1.0, 1.0))
    close = _clamp_action(env, 1.0)
    for _ in range(2 * HOLD_STEPS):
        _, _, term, _, info = env.step(close)
        assert not info["success"] and not term
        assert info["holding_s"] <= 1.0 / 500 + 1e-12  # at most the one physics step


def test_a_half_closed_clamp_is_no_grasp(env, monkeypatch):
    # the clamp stopped at 0.9 rad (more than half its travel, far short of its stop on the
    # wire): both jaws "touching" and the wire seated do not make that a grasp
    env.reset(seed=3, options={"images": False})
    u = env.unwrapped
    close, hold = _clamp_action(env, 1.0), np.zeros(env.action_space.shape, np.float32)
    for _ in range(40):
        *_, info = env.step(close)
        if info["clamp_rad"] >= 0.85:
            break
    assert 0.85 <= info["clamp_rad"] < u.clamp_closed_rad
    assert info["clamp_rad"] > 0.5 * u._hi[list(u._act_joint).index(u._clamp_joint)]
    _fake(monkeypatch, env)
    for _ in range(2 * HOLD_STEPS):
        _, _, term, _, info = env.step(hold)
        assert info["clamp_rad"] < u.clamp_closed_rad
        assert not info["clamp_closed"] and not info["success"] and not term


def test_the_controller_closes_to_the_envs_threshold(env):
    assert ArmModel().clamp_closed_rad == env.unwrapped.clamp_closed_rad == pytest.approx(1.56)


def test_start_poses_drawn_again_are_counted(env):
    redraws = [env.reset(seed=s, options={"images": False})[1]["start"]["start_redraws"]
               for s in range(40)]
    assert all(isinstance(r, int) and r >= 0 for r in redraws)
    assert any(r > 0 for r in redraws)  # starts hooked on the wire happen and are drawn again
