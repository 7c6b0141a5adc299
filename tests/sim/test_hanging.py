"""The robot that hangs on the wire (``dynamics="hanging"``): its swing, the wind, the wire's
vibration, the IMU, the reset options."""

import math
from dataclasses import asdict
from types import SimpleNamespace

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim
from sim.config import GenerationOptions, frame_rng, sample_frame
from sim.hanging import (
    AEOLIAN_WIND_MPS,
    IMU_NAMES,
    SWING_AMPLITUDE_DEG,
    SWING_PERIOD_S,
    WORK_WIND_LIMIT_MPS,
    Wind,
    aeolian,
    draw_still_motion,
    pendulum_estimate,
    still_wire_sweep,
    wire_speed_mps,
)
from sim.line import GW_DIAMETER_MM
from sim.scene import ARM_PREFIX


@pytest.fixture(scope="module")
def env():
    e = gym.make(sim.ENV_ID, dynamics="hanging").unwrapped
    yield e
    e.close()


def _trace(env, seed, steps, wind=0.0, heading=90.0, base_yaw=0.0, move_steps=0):
    obs, info = env.reset(seed=seed, options={"images": False, "wind_mps": wind,
                                              "wind_direction_deg": heading})
    out = []
    for k in range(steps):
        a = np.zeros(env.action_space.shape, np.float32)
        if k < move_steps:
            a[0] = base_yaw
        obs, _, term, trunc, step = env.step(a)
        out.append({**step, "imu": obs["imu"]})
        assert not term and not trunc
    return info, out


def test_passes_the_checker_and_has_the_imu(env):
    check_env(env)
    assert env.imu_names == list(IMU_NAMES)
    obs, _ = env.reset(seed=3, options={"images": False})
    assert obs["imu"].shape == (len(IMU_NAMES),) and obs["imu"].dtype == np.float32


def test_the_base_swings_when_the_arm_moves(env):
    _, still = _trace(env, 21, 40)
    _, moved = _trace(env, 21, 40, base_yaw=0.8, move_steps=15)
    diff = np.abs(np.array([s["chassis_roll_deg"] for s in moved])
                  - np.array([s["chassis_roll_deg"] for s in still]))
    assert diff.max() > 0.3  # degrees: the arm's reaction and its weight turned off centre


def test_swing_period_matches_the_pendulum_estimate(env):
    info, steps = _trace(env, 5, 200)
    roll = np.array([s["chassis_roll_deg"] for s in steps])
    y = roll - roll[100:].mean()
    crossings = np.flatnonzero(np.diff(np.sign(y)) != 0)
    period = 2 * np.diff(crossings).mean() / env.metadata["render_fps"]
    estimate = info["hanging"]["roll_period_estimate_s"]
    assert period == pytest.approx(estimate, rel=0.1)
    assert 0.5 < estimate < 3.0


def test_calm_is_calm_and_the_wind_moves_the_wire_with_the_arm_still(env):
    calm_info, calm = _trace(env, 7, 40, wind=0.0)
    windy_info, windy = _trace(env, 7, 40, wind=4.0)
    assert calm_info["hanging"]["vibration_amplitude_mm"] == 0.0
    assert all(s["wind_mps"] == 0.0 and s["wind_speed_now_mps"] == 0.0 for s in calm)
    assert all(abs(s["wire_offset_mm"]) < 0.05 for s in calm)  # the arm is clear of it
    assert windy_info["hanging"]["vibration_amplitude_mm"] > 0.5
    offsets = [s["wire_offset_mm"] for s in windy]
    assert np.ptp(offsets) > 1.0
    # the same seed, the same arm, the same release: only the wire moved
    depth = np.abs(np.array([s["depth_m"] for s in windy])
                   - np.array([s["depth_m"] for s in calm]))
    assert depth.max() > 0.001
    assert all(s["wind_mps"] == 4.0 for s in windy)


def test_imu_reads_the_chassis(env):
    _, steps = _trace(env, 9, 30)
    roll_imu = np.degrees([s["imu"][0] for s in steps])
    roll = np.array([s["chassis_roll_deg"] for s in steps])
    assert np.abs(roll_imu - roll).max() < 0.6  # 0.1 degree of attitude noise
    accel_z = np.array([s["imu"][7] for s in steps])
    assert np.abs(accel_z - 9.81).max() < 0.5  # gravity, plus the swing's small accelerations
    gyro_x = np.array([s["imu"][2] for s in steps])
    rate = np.gradient(np.radians(roll)) * env.metadata["render_fps"]
    assert np.corrcoef(gyro_x, rate)[0, 1] > 0.9


def test_same_seed_same_episode(env):
    a = _trace(env, 13, 10, wind=None)
    b = _trace(env, 13, 10, wind=None)
    assert a[0]["hanging"] == b[0]["hanging"]
    for x, y in zip(a[1], b[1], strict=True):
        assert x["chassis_roll_deg"] == y["chassis_roll_deg"]
        assert np.array_equal(x["imu"], y["imu"])


def test_drawn_wind_is_within_the_working_range(env):
    winds = [env.reset(seed=s, options={"images": False})[1]["hanging"]["wind_mps"]
             for s in range(30)]
    assert min(winds) >= 0.0 and max(winds) <= WORK_WIND_LIMIT_MPS
    assert np.ptp(winds) > 5.0  # spread over the range, not one value


@pytest.mark.parametrize("options, needle", [
    ({"wind_mps": -1.0}, "wind speed >= 0"),
    ({"wind_mps": "calm"}, "wind speed >= 0"),
    ({"wind_mps": float("nan")}, "wind speed >= 0"),
    ({"wind_direction_deg": "north"}, "angle in degrees"),
])
def test_bad_wind_options_are_refused(env, options, needle):
    with pytest.raises(ValueError, match=needle):
        env.reset(seed=0, options=options)


def test_the_clamp_is_self_locking_and_closes_at_the_still_worlds_speed(env):
    """The worm: closed, the lever does not give (under a hundredth of a radian in 0.2 s) to
    an opening torque of twice the hanging robot's weight on its 45 mm lever (30 N m, twice
    what its drive can give), while it closes from open to 1.5 rad in the still world's 0.8 s
    (the joint's 2 rad/s) and its drive opens it again as fast."""
    m, d = env._maker.scene.model, env._maker.scene.data
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, ARM_PREFIX + "clamp")
    joint = m.actuator_trnid[k, 0]
    q_adr, dof = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
    assert env._hanging.clamp_squeeze_nm == pytest.approx(15.2, abs=0.1)
    env.reset(seed=11, options={"images": False, "wind_mps": 0.0})
    act = np.zeros(env.action_space.shape, np.float32)

    def steps_until(sign, done):
        act[k] = sign
        for n in range(1, 25):
            env.step(act)
            if done(d.qpos[q_adr]):
                return n / env.metadata["render_fps"]
        raise AssertionError("the clamp did not move")

    assert 0.7 <= steps_until(1.0, lambda q: q >= 1.5) <= 0.95
    act[k] = 0.0
    *_, info = env.step(act)
    q_closed = float(d.qpos[q_adr])
    for _ in range(int(0.2 / m.opt.timestep)):
        env._hanging.lock_clamp(d)
        d.qfrc_applied[dof] = -30.0
        mujoco.mj_step(m, d)
    d.qfrc_applied[dof] = 0.0
    assert abs(float(d.qpos[q_adr]) - q_closed) < 0.01
    assert steps_until(-1.0, lambda q: q <= 0.05) <= 0.95


def test_the_physics_step_is_finer_while_the_clamp_is_at_work(env):
    """A wire vibrating at up to 81 Hz needs a faster contact than the 2 ms step's (two steps,
    about 40 Hz) where the clamp closes on it: once the clamp is off its open stop the step is
    0.5 ms, the wire's and the clamp's contacts at two of those, and the control step still
    50 ms of simulated time; with the clamp open again, back to 2 ms."""
    m, d = env._maker.scene.model, env._maker.scene.data
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, ARM_PREFIX + "clamp")
    q_adr = m.jnt_qposadr[m.actuator_trnid[k, 0]]
    wire = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "wire_collision")
    env.reset(seed=12, options={"images": False, "wind_mps": 0.0})
    act = np.zeros(env.action_space.shape, np.float32)

    def step():
        t = env._t
        env.step(act)
        assert env._t - t == pytest.approx(1.0 / env.metadata["render_fps"])
        return m.opt.timestep, m.geom_solref[wire, 0], m.jnt_solref[m.actuator_trnid[k, 0], 0]

    assert step() == pytest.approx((0.002, 0.004, 0.004))
    act[k] = 1.0
    step()  # the clamp leaves its stop during this step
    assert step() == pytest.approx((0.0005, 0.001, 0.001))
    act[k] = -1.0
    for _ in range(40):  # open again within 2 s
        if d.qpos[q_adr] <= 0.01:
            break
        step()
    act[k] = 0.0
    assert step() == pytest.approx((0.002, 0.004, 0.004))


def test_aeolian_vibration_follows_the_strouhal_rule():
    wind = Wind(4.0, math.pi / 2, 0)
    v = aeolian(wind, 1500.0, 0.6, 1.0, 0.0)
    assert v.frequency_hz == pytest.approx(0.185 * 4.0 / 0.016)
    assert v.loop_m == pytest.approx(math.sqrt(9.81 * 1500.0) / (2 * v.frequency_hz))
    assert v.antinode_m == pytest.approx(0.008)  # one diameter peak to peak
    assert v.amplitude_m <= v.antinode_m
    along = aeolian(Wind(4.0, 0.0, 0), 1500.0, 0.6, 1.0, 0.0)  # along the wire: no shedding
    strong = aeolian(Wind(AEOLIAN_WIND_MPS[1] + 1, math.pi / 2, 0), 1500.0, 0.6, 1.0, 0.0)
    assert along.amplitude_m == 0.0 and strong.amplitude_m == 0.0


def test_gusts_have_the_turbulence_models_spread():
    w = Wind(8.0, 0.0, 123)
    samples = []
    for _ in range(20000):
        w.advance(1.0)
        samples.append(w.gust_mps)
    assert np.std(samples) == pytest.approx(0.16 * (0.75 * 8.0 + 5.6), rel=0.08)
    assert Wind(0.0, 0.0, 1).sigma_mps == 0.0


def test_pendulum_estimate():
    p = pendulum_estimate(30.0, 0.25, 0.5)
    assert p["period_s"] == pytest.approx(2 * math.pi * math.sqrt((0.5 + 30 * 0.0625)
                                                                  / (30 * 9.81 * 0.25)))


def test_fixed_world_has_no_wind_and_no_imu():
    e = gym.make(sim.ENV_ID).unwrapped
    try:
        obs, info = e.reset(seed=3, options={"images": False})
        assert "imu" not in obs and info["wind_mps"] == 0.0 and info["hanging"] == {}
        *_, step = e.step(np.zeros(e.action_space.shape, np.float32))
        assert step["chassis_roll_deg"] == 0.0 and step["wind_mps"] == 0.0
        with pytest.raises(ValueError, match="dynamics='hanging'"):
            e.reset(seed=3, options={"wind_mps": 2.0})
    finally:
        e.close()
    with pytest.raises(ValueError, match="dynamics must be one of"):
        gym.make(sim.ENV_ID, dynamics="swinging")


MOTION_FIELDS = {"wind_mps", "wind_direction_deg", "vibration_hz", "vibration_amplitude_mm",
                 "vibration_phase_deg", "chassis_roll_rate_degps"}


def _still_and_moving(seed, set_name, i):
    opts = GenerationOptions()
    still = sample_frame(frame_rng(seed, set_name, i), set_name, opts, 4, 6)
    rng = frame_rng(seed, set_name, i)
    moving = sample_frame(rng, set_name, opts, 4, 6)
    draw_still_motion(rng, moving)
    return still, moving


def test_a_hanging_frame_is_the_still_frame_with_the_motion_drawn_after_it():
    still, moving = _still_and_moving(5, "B", 3)
    a, b = asdict(still), asdict(moving)
    assert {k for k in a if a[k] != b[k]} <= MOTION_FIELDS
    assert all(a[k] == 0.0 for k in MOTION_FIELDS)
    assert moving.wind_mps > 0 and moving.chassis_roll_rate_degps != 0


def test_hanging_frames_draw_the_wind_the_vibration_and_the_swing_in_their_ranges():
    d = GW_DIAMETER_MM / 1000.0
    vibrating = 0
    for i in range(300):
        c = _still_and_moving(8, "A", i)[1]
        assert 0.0 <= c.wind_mps <= WORK_WIND_LIMIT_MPS
        cross = abs(c.wind_mps * math.sin(math.radians(c.wind_direction_deg)))
        if AEOLIAN_WIND_MPS[0] <= cross <= AEOLIAN_WIND_MPS[1]:
            assert c.vibration_hz == pytest.approx(0.185 * cross / d)
        else:
            assert c.vibration_hz == 0.0 and c.vibration_amplitude_mm == 0.0
        assert 0.0 <= c.vibration_amplitude_mm <= 1000 * d / 2 + 1e-9  # one diameter p-p
        vibrating += c.vibration_amplitude_mm > 0
        top = math.radians(SWING_AMPLITUDE_DEG) * 2 * math.pi / SWING_PERIOD_S
        assert abs(math.radians(c.chassis_roll_rate_degps)) <= top + 1e-9
    assert 0.2 < vibrating / 300 < 0.9


def test_a_still_frames_wire_sweep_is_its_vibration_over_the_exposure():
    c = SimpleNamespace(vibration_amplitude_mm=8.0, vibration_hz=40.0, vibration_phase_deg=0.0)
    lo, hi = still_wire_sweep(c, 0.025)  # a whole period: the peak to peak
    assert lo == pytest.approx(-0.008, abs=1e-4) and hi == pytest.approx(0.008, abs=1e-4)
    speed = wire_speed_mps(c)
    assert speed == pytest.approx(2 * math.pi * 40 * 0.008)
    lo, hi = still_wire_sweep(c, 1e-4)  # a short one: rising at that speed, so lower before
    assert hi == pytest.approx(0.0, abs=1e-9) and lo == pytest.approx(-speed * 1e-4, rel=0.01)
    assert still_wire_sweep(SimpleNamespace(vibration_amplitude_mm=0.0, vibration_hz=0.0,
                                            vibration_phase_deg=0.0), 0.03) == (0.0, 0.0)


def test_the_envs_wire_sweep_is_the_wires_path_over_the_exposure(env):
    env.reset(seed=0, options={"images": False, "wind_mps": 0.0})
    h = env._maker.scene.model.opt.timestep
    t = np.arange(26) * h - 25 * h  # the last control step's physics steps, to now
    env._wire_z = list(0.004 * np.sin(2 * math.pi * 40.0 * t))
    lo, hi = env._wire_sweep(0.025)  # a whole period: the swing's both ends
    assert lo == pytest.approx(-0.004, abs=3e-4) and hi == pytest.approx(0.004, abs=3e-4)
    lo, hi = env._wire_sweep(0.004)  # rising through its rest at the end: lower before
    assert hi == pytest.approx(0.0, abs=1e-9) and -0.0045 < lo < -0.003
    env._wire_z = [0.001] * 26
    assert env._wire_sweep(0.025) == (0.0, 0.0)


def test_the_episodes_config_records_its_wind_and_vibration(env):
    """What an episode's row records of its config is the wind and the vibration it drew (a
    still frame's columns of the same names would otherwise read calm)."""
    _, info = env.reset(seed=4, options={"images": False, "wind_mps": 5.0,
                                         "wind_direction_deg": 90.0})
    c, h = info["config"], info["hanging"]
    assert h["vibration_amplitude_mm"] > 0
    for k in ("wind_mps", "wind_direction_deg", "vibration_hz", "vibration_amplitude_mm"):
        assert float(c[k]) == pytest.approx(h[k], rel=1e-5, abs=1e-9), k
