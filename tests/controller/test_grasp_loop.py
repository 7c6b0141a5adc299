"""The closed loop: the arm finds, aligns, approaches and grasps, within its limits, and the same
seed gives the same episode whatever the number of workers."""

import json
import pathlib

import gymnasium as gym
import numpy as np
import pytest

import sim
from controller.app.episodes import EpisodeTask, SourceSpec, episode_tasks, run_tasks, summarise
from controller.arm import ArmModel
from controller.grasp import GraspState
from controller.loop import PerturbedOracleSource, run_episode

ORACLE_SEEDS = 100  # episodes 0..19 play env seeds 100..119

# The tests that play many closed-loop episodes (seconds each) are slow; those of one episode
# without images (a third of a second) are quick.


@pytest.fixture(scope="module")
def oracle_runs():
    """20 short oracle episodes on 2 workers (steps kept)."""
    return run_tasks(episode_tasks(20, ORACLE_SEEDS, SourceSpec("oracle"), keep_steps=True),
                     workers=2, progress=False)


@pytest.mark.slow
def test_oracle_servo_converges_from_random_starts(oracle_runs):
    rows = [r for r, _ in oracle_runs]
    s = summarise(rows)
    # 20 of 20 here, and 200 of 200 on the README's episodes: a failure rate below 3 / 200
    # (the rule of three's 95 % bound), whose binomial SE on 20 episodes is 0.027; 3 SE below
    # 0.985 is 0.90 of the 20, 19 episodes
    assert s["successes"] >= 19, [(r["seed"], r["reason"], r["last_transition"]) for r in rows]
    for r in rows:
        if r["success"]:
            assert r["time_to_grasp_s"] < 20
            assert r["seat_mm"] <= 3.0 and r["seat_deg"] <= 3.0


@pytest.mark.slow
def test_rows_name_the_episode_and_its_draws(oracle_runs):
    rows = [r for r, _ in oracle_runs]
    assert [r["seed"] for r in rows] == list(range(ORACLE_SEEDS, ORACLE_SEEDS + 20))
    assert [r["set"] for r in rows] == ["A", "B"] * 10
    for key in ("start_below_m", "start_lateral_m", "start_angle_deg", "sun_elevation_deg",
                "reason", "transitions", "realtime_factor", "seat_mm"):
        assert key in rows[0]
    grasped = next(r for r in rows if r["success"])
    assert "verify" in grasped["transitions"]
    # the clamp closed on the wire, at its stop there (1.58 to 1.59 rad)
    assert "clamp closed on the wire" in grasped["last_transition"]
    assert "(1.5" in grasped["last_transition"]


@pytest.mark.slow
def test_joint_and_velocity_limits_hold_on_every_step(oracle_runs):
    arm = ArmModel()
    tol = 1e-3
    for _, steps in oracle_runs:
        q = np.array([s["qpos"] for s in steps])
        cmd = np.array([s["qdot_cmd"] for s in steps])
        qvel = np.array([s["qvel"] for s in steps])
        assert np.all(q >= arm.lower - tol) and np.all(q <= arm.upper + tol)
        assert np.all(np.abs(cmd) <= arm.velocity_limit + 1e-9)
        assert np.all(np.abs(qvel) <= arm.velocity_limit * (1 + 0.05))


@pytest.mark.slow
def test_two_workers_equal_one(oracle_runs):
    one = run_tasks(episode_tasks(3, ORACLE_SEEDS, SourceSpec("oracle"), keep_steps=True),
                    workers=1, progress=False)
    for (r1, s1), (r2, s2) in zip(one, oracle_runs[:3], strict=False):
        drop = ("wall_s", "realtime_factor")
        assert {k: v for k, v in r1.items() if k not in drop} == \
            {k: v for k, v in r2.items() if k not in drop}
        assert s1 == s2


@pytest.mark.slow
@pytest.mark.parametrize("errors", [
    {"dropout": 0.3},
    {"sigma_theta_deg": 1.0, "sigma_lambda_px": 2.0},
], ids=["dropout", "noisy"])
def test_grasp_survives_dropouts_and_noisy_features(errors):
    spec = SourceSpec("perturbed", **errors)
    out = run_tasks(episode_tasks(2, 300, spec, keep_steps=True), progress=False)
    for row, steps in out:
        assert row["success"], (row["reason"], row["last_transition"])
        measured = [s["det_found"] for s in steps if s["has_wire"]]
        if "dropout" in errors:  # the dropouts did happen, and the tracker held through them
            # at their rate: within 3 binomial SE of 0.3 on this episode's frames (about 210:
            # SE 0.032; 0.29 and 0.28 measured)
            p, n = errors["dropout"], len(measured)
            assert abs((1 - np.mean(measured)) - p) <= 3 * np.sqrt(p * (1 - p) / n)
        else:
            err = [abs(s["det_lambda_px"] - s["true_lambda_px"]) for s in steps
                   if s["det_found"]]
            assert 1.0 < np.mean(err) < 3.0


@pytest.mark.slow
def test_states_and_reasons_are_logged(oracle_runs):
    from controller.loop import REASONS

    for row, steps in oracle_runs:
        assert row["reason"] in REASONS
        assert {s["state"] for s in steps} <= {g.value for g in GraspState}


@pytest.mark.slow
def test_a_broken_strand_by_the_grasp_point_is_not_taken_for_the_wire():
    """Env seed 1070 (set A): a broken strand hangs off the wire 5 cm from the grasp point and
    one beam of the fan sees it about 20 mm nearer than the wire; the nearest hit read it, the
    approach stopped short and the clamp closed on a wire not down in the groove.  The depth
    from the hits grouped with the central beam's follows the wire: seated, grasped."""
    task = EpisodeTask(0, 1070, "A", SourceSpec("detector", "ahsl-plus"), True)
    ((row, steps),) = run_tasks([task], workers=1, progress=False)
    assert int(row["broken_strand"]) == 1 and abs(float(row["broken_strand_x_m"])) < 0.06
    assert row["success"] == 1, row["reason"]
    # near the seat (true distance under 0.15 m) the depth used is the wire's, to 3 mm
    near = [s for s in steps if s["true_depth_m"] < 0.15 and s["depth_m"] == s["depth_m"]]
    assert near
    assert max(abs(s["depth_m"] - s["true_depth_m"]) for s in near) < 0.003


@pytest.fixture(scope="module")
def plain_env():
    env = gym.make(sim.ENV_ID).unwrapped
    yield env
    env.close()


@pytest.mark.parametrize("latency, overlap", [(0, "drawing"), (1, "drawing"), (2, "drawing"),
                                              (1, "thread"), (2, "thread")])
def test_features_reach_the_controller_latency_steps_after_their_frame(plain_env, latency,
                                                                      overlap):
    res = run_episode(plain_env, 101, images=False, latency_steps=latency, overlap=overlap)
    assert res.success, res.reason
    steps = res.steps
    for k, s in enumerate(steps):
        # the oracle's features of frame max(0, k - latency): the arm waits for the first one
        frame = steps[max(0, k - latency)]
        assert (s["theta_deg"], s["lambda_px"]) == \
            (frame["true_theta_deg"], frame["true_lambda_px"]), k


@pytest.mark.slow
def test_an_episode_with_latency_is_the_same_every_time(plain_env):
    """The source works while the env steps (on the loop's thread while the renderer draws,
    or on a worker thread through the step): its tracker and noise still see the frames in
    order, so a seed gives one episode, either way."""
    runs = [run_episode(plain_env, 102, images=False, latency_steps=1, overlap=overlap,
                        source=PerturbedOracleSource(1.0, 2.0, dropout=0.2))
            for overlap in ("drawing", "drawing", "thread")]
    # (compared as text: a depth of nan, no beam hit, is not equal to itself)
    assert runs[0].success
    assert json.dumps(runs[0].steps) == json.dumps(runs[1].steps) == json.dumps(runs[2].steps)


def test_the_source_runs_during_the_next_step_while_the_renderer_draws(plain_env):
    """With the default overlap each frame's source call happens inside the env step that
    draws the next frame (the first one before any step: the arm waits for it)."""
    calls = []
    real_step = type(plain_env).step

    class Source(PerturbedOracleSource):
        def __call__(self, obs, info):
            calls.append(in_step[0])
            return super().__call__(obs, info)

    in_step = [False]

    def step(self, action):
        in_step[0] = True
        try:
            return real_step(self, action)
        finally:
            in_step[0] = False

    type(plain_env).step = step
    try:
        res = run_episode(plain_env, 101, images=False, latency_steps=1, source=Source())
    finally:
        type(plain_env).step = real_step
    assert res.success
    assert calls[0] is False and all(calls[1:]) and len(calls) == len(res.steps)


def test_a_source_error_reaches_the_loop_and_the_env_plays_on(plain_env):
    class Failing(PerturbedOracleSource):
        n = 0

        def __call__(self, obs, info):
            self.n += 1
            if self.n == 5:
                raise RuntimeError("the detector broke")
            return super().__call__(obs, info)

    with pytest.raises(RuntimeError, match="the detector broke"):
        run_episode(plain_env, 101, images=False, latency_steps=1, source=Failing())
    assert run_episode(plain_env, 101, images=False, latency_steps=1).success


def test_a_bad_overlap_is_refused(plain_env):
    with pytest.raises(ValueError, match="overlap"):
        run_episode(plain_env, 101, images=False, overlap="process")


@pytest.mark.parametrize("bad", [-1, 1.5, "1"])
def test_a_bad_latency_is_refused(plain_env, bad):
    with pytest.raises(ValueError, match="latency_steps"):
        run_episode(plain_env, 101, images=False, latency_steps=bad)


def test_a_detector_without_detect_is_refused_before_the_episode(plain_env):
    with pytest.raises(TypeError, match=r"detect\(image\) method"):
        run_episode(plain_env, 101, detector=pathlib.Path("model.npz"))  # a path, not a model


def _oracle_episode(seed: int, set_name: str | None, dynamics: str = "fixed"):
    """One oracle-fed episode without images, in an env of its own."""
    env = gym.make(sim.ENV_ID, dynamics=dynamics).unwrapped
    try:
        return run_episode(env, seed, images=False, set_name=set_name)
    finally:
        env.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed, set_name, hz, mm",
                         [(1001, None, 50.0, 7.0), (1045, "B", 70.0, 5.5)])
def test_a_vibrating_wire_is_grasped_and_held(seed, set_name, hz, mm):
    """The robot hanging on the wire, the wind across it: the wire at the grasp point vibrates
    at 53 Hz with 7.5 mm of free amplitude (seed 1001), or at 71 Hz with 5.6 mm (seed 1045, set
    B).  The oracle-fed loop closes the self-locking clamp on it and the env confirms the grasp
    by the still world's rule (both jaws on the wire at the same instant, the clamp at its stop,
    the wire seated, 0.5 s).  Before the rollers' contacts were made stiff and the clamp
    self-locking, the wire passed into the rollers and the clamp closed on nothing on 1001; at
    71 Hz it still did, three times, until the step was made finer while the clamp works."""
    r = _oracle_episode(seed, set_name, "hanging")
    assert r.start["vibration_amplitude_mm"] > mm and r.start["vibration_hz"] > hz
    assert r.success, (r.reason, r.transitions[-1])


@pytest.mark.slow
def test_the_approach_keeps_clear_of_the_damper_beside_the_grasp_point():
    """Seed 1015 (set B): a suspension clamp 0.52 m to one side of the grasp point and its
    damper 0.54 m to the other, the damper's weight reaching to 0.20 m of it.  As it aligned and
    approached, the hand drifted 0.12 m along the wire into the weight (a collision, with the
    oracle's exact features); knowing the fittings from ``info["fittings"]``, the loop keeps
    the hand 2 cm clear of them and grasps."""
    r = _oracle_episode(1015, "B")
    assert r.config["obstacle"] == "clamp"
    assert r.success, (r.reason, r.transitions[-1])


@pytest.mark.slow
def test_an_arm_at_full_stretch_reaches_along_the_wire_towards_its_shoulder():
    """Seed 1190, the robot hanging on the wire: the camera starts 0.30 m below it and the
    chassis sags as the arm reaches up; the approach stalled with the elbow straight, 16 mm short
    of the seat ("limit reached").  Once the arm comes near full stretch the loop moves the
    groove along the wire towards the shoulder, where the wire is nearer, and grasps."""
    r = _oracle_episode(1190, "A", "hanging")
    assert r.start["start_below_m"] > 0.29
    assert r.success, (r.reason, r.transitions[-1])


@pytest.mark.slow
def test_an_approach_stopped_by_a_vibrating_wire_between_the_flanges_closes_and_grasps():
    """Seed 3113, the robot hanging on the wire, the wire vibrating at 40 Hz: its crests hammer
    the groove's rollers (tens of newtons, the chassis pitching under them) and the approach
    stalled 2 mm short of "pressed in" ("limit reached").  With the wire between the flanges
    the loop closes the clamp on it, and the pinch roller seats it."""
    r = _oracle_episode(3113, "B", "hanging")
    assert r.start["vibration_hz"] > 30
    stalled = [tr for tr in r.transitions if "between the groove's flanges" in tr.reason]
    assert stalled and stalled[0].target is GraspState.CLOSE, r.transitions
    assert r.success, (r.reason, r.transitions[-1])
