"""The grasp state machine driven by synthetic features (no simulator), and how the loop names an
episode's outcome (``controller.loop._classify``)."""

import numpy as np
import pytest

from controller.arm import SERVO_JOINTS, ArmModel
from controller.grasp import CLOSED_ON_NOTHING, NOT_SEATED, Features, GraspController, GraspState
from controller.loop import REASONS, _classify

SEATED_M = 0.1  # the arm's camera-to-groove distance at home (the env's seated_depth_m)
DT = 0.05


@pytest.fixture(scope="module")
def arm():
    return ArmModel()


def controller(arm, **kw):
    return GraspController(arm, SEATED_M, dt=DT, **kw)


def q_with_clamp(arm, clamp):
    q = arm.home_q.copy()
    q[arm.q_index["clamp"]] = clamp
    return q


SEATED = Features(True, 0.0, 0.0, SEATED_M)  # aligned and pressed into the groove
ON_WIRE_RAD = 1.585  # where the clamp stops on a seated wire (measured in the env: 1.58-1.59)


def on_wire_q(arm):
    return q_with_clamp(arm, ON_WIRE_RAD)


def serve_until_it_leaves_the_approach(ctl, q, f):
    """Act on the same joints and features from t = 0 until ALIGN and APPROACH are left (at
    most 10 s)."""
    t = 0.0
    while ctl.state in (GraspState.ALIGN, GraspState.APPROACH) and t < 10:
        ctl.act(q, f, t)
        t += DT


def close_once(ctl, arm, t):
    """From ALIGN with the wire seated: through APPROACH to CLOSE, then the clamp closes and
    VERIFY starts; returns the time after it."""
    open_q, shut_q = q_with_clamp(arm, 0.0), on_wire_q(arm)
    assert ctl.state is GraspState.ALIGN
    qdot = ctl.act(open_q, SEATED, t)
    assert ctl.state is GraspState.CLOSE
    assert qdot[arm.q_index["clamp"]] > 0  # closing
    t += DT
    ctl.act(shut_q, SEATED, t)
    assert ctl.state is GraspState.VERIFY
    return t + DT


def test_unconfirmed_grasps_are_retried_then_aborted(arm):
    ctl = controller(arm, max_retries=2, verify_s=1.5)
    clamp = arm.q_index["clamp"]
    shut_q = on_wire_q(arm)
    t = 0.0
    for attempt in range(3):
        t = close_once(ctl, arm, t)
        verify_start = ctl.transitions[-1].time_s
        # VERIFY keeps squeezing until verify_s has passed without the env's confirmation
        while ctl.state is GraspState.VERIFY and t < 100:
            qdot = ctl.act(shut_q, SEATED, t)
            assert qdot[clamp] > 0
            t += DT
        waited = ctl.transitions[-1].time_s - verify_start
        assert 1.5 < waited <= 1.5 + DT + 1e-9
        if attempt < 2:
            assert ctl.state is GraspState.RETRY and ctl.retries == attempt + 1
            reason = ctl.transitions[-1].reason
            assert "not confirmed" in reason and "retry" in reason, reason
            # RETRY opens the clamp, and realigns once it is open
            qdot = ctl.act(q_with_clamp(arm, 0.5), SEATED, t)
            assert ctl.state is GraspState.RETRY and qdot[clamp] < 0
            t += DT
            ctl.act(q_with_clamp(arm, 0.0), SEATED, t)
            assert ctl.state is GraspState.ALIGN
            t += DT
    assert ctl.state is GraspState.ABORT and ctl.retries == 2 and not ctl.limit_reached
    assert "no retries" in ctl.transitions[-1].reason
    # ABORT stands still
    np.testing.assert_array_equal(ctl.act(shut_q, SEATED, t), 0.0)
    path = [(tr.source, tr.target) for tr in ctl.transitions]
    S = GraspState
    one = [(S.ALIGN, S.APPROACH), (S.APPROACH, S.CLOSE), (S.CLOSE, S.VERIFY)]
    assert path == (one + [(S.VERIFY, S.RETRY), (S.RETRY, S.ALIGN)]) * 2 + one + \
        [(S.VERIFY, S.ABORT)]
    times = [tr.time_s for tr in ctl.transitions]
    assert times == sorted(times)
    assert _classify({"success": False}, ctl) == NOT_SEATED


def test_no_retries_aborts_at_the_first_unconfirmed_grasp(arm):
    ctl = controller(arm, max_retries=0, verify_s=0.5)
    t = close_once(ctl, arm, 0.0)
    shut_q = on_wire_q(arm)
    while ctl.state is GraspState.VERIFY and t < 5:
        ctl.act(shut_q, SEATED, t)
        t += DT
    assert ctl.state is GraspState.ABORT and ctl.retries == 0
    verify, abort = ctl.transitions[-2:]
    assert (verify.target, abort.source, abort.target) == (GraspState.VERIFY,) * 2 + \
        (GraspState.ABORT,)
    assert 0.5 < abort.time_s - verify.time_s <= 0.5 + DT + 1e-9  # after verify_s, not later


def test_a_clamp_that_goes_past_the_wires_stop_closed_on_nothing(arm):
    ctl = controller(arm, max_retries=0)
    clamp = arm.q_index["clamp"]
    ctl.act(q_with_clamp(arm, 0.0), SEATED, 0.0)
    assert ctl.state is GraspState.CLOSE
    # the clamp passes its stop on the wire and nears the joint's end: no wire in the jaw
    ctl.act(q_with_clamp(arm, arm.upper[clamp] - 0.01), SEATED, DT)
    assert ctl.state is GraspState.ABORT and ctl.failed_grasp == CLOSED_ON_NOTHING
    assert _classify({"success": False}, ctl) == CLOSED_ON_NOTHING


def test_a_clamp_that_stops_short_of_its_stop_is_not_seated(arm):
    ctl = controller(arm, max_retries=1, close_timeout_s=2.0)
    short_q = q_with_clamp(arm, arm.clamp_closed_rad - 0.03)  # the wire sits high in the groove
    t = 0.0
    while ctl.state in (GraspState.ALIGN, GraspState.APPROACH, GraspState.CLOSE) and t < 5:
        ctl.act(short_q, SEATED, t)
        t += DT
    assert ctl.state is GraspState.RETRY and ctl.failed_grasp == NOT_SEATED
    close = next(tr for tr in ctl.transitions if tr.target is GraspState.CLOSE)
    assert 2.0 < ctl.transitions[-1].time_s - close.time_s <= 2.0 + DT + 1e-9
    assert "short of its stop" in ctl.transitions[-1].reason


def test_an_alignment_that_makes_no_progress_aborts_with_limit_reached(arm):
    ctl = controller(arm, align_stall_s=4.0)
    q = arm.home_q.copy()
    stuck = Features(True, 0.0, 30.0, 0.25)  # 30 px off, far enough not to back off first
    t = 0.0
    while ctl.state is GraspState.ALIGN and t < 10:
        qdot = ctl.act(q, stuck, t)
        if ctl.state is GraspState.ALIGN:
            assert np.abs(qdot).max() > 0  # it is trying
        q = q + qdot * DT  # the arm follows; the line does not move
        t += DT
    assert ctl.state is GraspState.ABORT and ctl.limit_reached
    assert 4.0 < ctl.transitions[-1].time_s <= 4.0 + 2 * DT
    reason = ctl.transitions[-1].reason  # what stalled, and where: λ's figure
    assert "alignment stalled" in reason and "30.0 px" in reason, reason
    np.testing.assert_array_equal(ctl.act(q, stuck, t), 0.0)
    assert _classify({"success": False}, ctl) == "limit reached"


def test_a_joint_stopped_inside_its_range_is_left_out_and_the_others_align(arm):
    # the palm against the forearm stops the wrist well inside its range: the arm model does
    # not know that stop, but the wrist lags its commands; the other joints take over
    ctl = controller(arm)
    wp = arm.q_index["wrist_pitch"]
    servo = [arm.q_index[j] for j in ("base_yaw", "shoulder_pitch", "elbow_pitch",
                                      "wrist_roll")]
    q = arm.home_q.copy()
    commanded = q[wp]
    t = 0.0
    for k in range(40):
        qdot = ctl.act(q, Features(True, 0.0, 30.0, 0.25), t)
        commanded += qdot[wp] * DT
        if k >= 10:  # found out within a few steps
            assert abs(commanded - q[wp]) <= ctl.blocked_lag_rad  # no wind-up against it
            assert abs(qdot[wp]) < 1e-9  # not pushed into the stop
            assert np.abs(qdot[servo]).max() > 0.05  # the others still align
        q = q + qdot * DT
        q[wp] = arm.home_q[wp]  # the stop
        t += DT
    assert ctl.state is GraspState.ALIGN


def test_an_alignment_that_keeps_improving_does_not_abort(arm):
    ctl = controller(arm, align_stall_s=4.0)
    for k in range(200):  # 10 s, λ shrinking 2 px a second: slow, but progress
        ctl.act(arm.home_q, Features(True, 0.0, 30.0 - 0.1 * k, 0.25), k * DT)
        assert ctl.state is GraspState.ALIGN, ctl.transitions
    assert not ctl.limit_reached


def test_an_approach_that_stops_closing_in_aborts_with_limit_reached(arm):
    ctl = controller(arm, stall_s=2.0)
    stopped = Features(True, 0.0, 0.0, 0.15)  # aligned, 50 mm short of the seat, not moving
    serve_until_it_leaves_the_approach(ctl, arm.home_q, stopped)
    assert ctl.state is GraspState.ABORT and ctl.limit_reached
    assert ctl.transitions[-1].source is GraspState.APPROACH
    assert 2.0 < ctl.transitions[-1].time_s <= 2.0 + 2 * DT


@pytest.mark.parametrize("short_mm", [3.0, 7.0, 9.0, 50.0])
def test_an_approach_stalled_with_the_wire_between_the_flanges_closes_on_it(arm, short_mm):
    """An approach that stops short by less than the groove is deep (8 mm) closes the clamp
    (whose pinch roller presses the wire down: the hanging robot's vibrating wire and pitching
    chassis stop such approaches); further out, or off the line, it aborts as before."""
    ctl = controller(arm, stall_s=2.0)
    stopped = Features(True, 0.0, 1.0, SEATED_M + short_mm / 1000)  # λ 1 px: on the line
    serve_until_it_leaves_the_approach(ctl, q_with_clamp(arm, 0.0), stopped)
    last = ctl.transitions[-1]
    assert last.source is GraspState.APPROACH and 2.0 < last.time_s <= 2.0 + 2 * DT
    if short_mm < 8.0:
        assert ctl.state is GraspState.CLOSE and not ctl.limit_reached
        assert f"stalled {short_mm:.1f} mm short" in last.reason, last.reason
    else:
        assert ctl.state is GraspState.ABORT and ctl.limit_reached


def test_an_approach_stalled_near_the_seat_but_off_the_line_aborts(arm):
    ctl = controller(arm, stall_s=2.0)
    off = Features(True, 0.0, 5.0, SEATED_M + 0.003)  # λ 5 px: more than twice close_px
    serve_until_it_leaves_the_approach(ctl, q_with_clamp(arm, 0.0), off)
    assert ctl.state is GraspState.ABORT and ctl.limit_reached


def test_a_held_estimate_stands_still_and_a_lost_wire_searches(arm):
    ctl = controller(arm)
    q = arm.home_q
    assert np.abs(ctl.act(q, Features(True, 0.0, 30.0, 0.25), 0.0)).max() > 0
    held = Features(True, 0.0, 30.0, 0.25, fresh=False)
    np.testing.assert_array_equal(ctl.act(q, held, DT), 0.0)
    assert ctl.state is GraspState.ALIGN
    ctl.act(q, Features(False), 2 * DT)
    assert ctl.state is GraspState.SEARCH and ctl.transitions[-1].reason == "wire lost"
    # the search moves the arm; a wire seen on confirm_frames fresh frames in a row ends it
    assert np.abs(ctl.act(q, Features(False), 3 * DT)).max() > 0
    for k in range(ctl.confirm_frames - 1):
        np.testing.assert_array_equal(ctl.act(q, Features(True, 0.0, 30.0, 0.25), (4 + k) * DT),
                                      0.0)  # stops and looks again
        assert ctl.state is GraspState.SEARCH
    ctl.act(q, Features(True, 0.0, 30.0, 0.25), 9 * DT)
    assert ctl.state is GraspState.ALIGN


def test_no_wire_at_the_start_searches(arm):
    ctl = controller(arm)
    ctl.act(arm.home_q, Features(False), 0.0)
    assert ctl.state is GraspState.SEARCH
    assert "no wire" in ctl.transitions[-1].reason
    assert _classify({"success": False}, ctl) == "wire not found"
    ctl.act(arm.home_q, Features(True, 0.0, 30.0, 0.25), DT)  # seen once, then gone
    assert _classify({"success": False}, ctl) == "wire lost"


def test_a_new_alignment_starts_afresh(arm):
    ctl = controller(arm)
    ctl._retreat_blocked, ctl._retreat, ctl._at_depth_since = True, (0.1, 0.0), 1.0
    ctl.state = GraspState.RETRY
    ctl._go(GraspState.ALIGN, 2.0, "clamp open again")
    assert not ctl._retreat_blocked and ctl._retreat is None
    ctl._go(GraspState.APPROACH, 3.0, "aligned")
    assert ctl._at_depth_since is None  # the seat wait starts again


# -- _classify: the episode's reason -----------------------------------------------------------

STATE_REASON = {  # the time ran out in this state (the wire seen before)
    GraspState.SEARCH: "wire lost",
    GraspState.ALIGN: "timeout",
    GraspState.APPROACH: "timeout",
    GraspState.CLOSE: "timeout",
    GraspState.VERIFY: "timeout",
    GraspState.RETRY: "timeout",
    GraspState.ABORT: "timeout",
}


def _in_state(arm, state, limit_reached=False, failed=None, saw=True):
    ctl = controller(arm)
    ctl.state, ctl.limit_reached, ctl.failed_grasp, ctl.saw_wire = (state, limit_reached, failed,
                                                                    saw)
    return ctl


@pytest.mark.parametrize("state", list(GraspState), ids=lambda s: s.value)
def test_an_unfinished_episode_is_named_by_the_state_it_ended_in(arm, state):
    info = {"success": False, "obstacle_contact": False}
    assert _classify(info, _in_state(arm, state)) == STATE_REASON[state]


def test_success_collision_and_limits_come_first(arm):
    verify = _in_state(arm, GraspState.VERIFY)
    assert _classify({"success": True, "obstacle_contact": False}, verify) == "grasped"
    # the env ends the episode on a collision whatever the controller was doing
    for state in GraspState:
        ctl = _in_state(arm, state, limit_reached=state is GraspState.ABORT)
        assert _classify({"success": False, "obstacle_contact": True}, ctl) == "collision"
    aborted = _in_state(arm, GraspState.ABORT, limit_reached=True)
    assert _classify({"success": False, "obstacle_contact": False}, aborted) == "limit reached"
    # the reset's info has neither key: an episode cut short there is not a success
    assert _classify({}, _in_state(arm, GraspState.ALIGN)) == "timeout"


def test_every_reason_is_reachable(arm):
    got = {_classify({"success": True}, _in_state(arm, GraspState.VERIFY)),
           _classify({"obstacle_contact": True}, _in_state(arm, GraspState.ALIGN)),
           _classify({}, _in_state(arm, GraspState.ABORT, limit_reached=True))}
    got |= {_classify({}, _in_state(arm, s)) for s in GraspState}
    got |= {_classify({}, _in_state(arm, GraspState.SEARCH, saw=False))}
    got |= {_classify({}, _in_state(arm, GraspState.ABORT, failed=why))
            for why in (CLOSED_ON_NOTHING, NOT_SEATED)}
    assert got == set(REASONS)


def test_a_state_change_that_must_act_at_once_acts_on_the_same_frame(arm):
    """A lost wire is searched for on the frame it is lost on (the arm starts backing off at
    once), and a wire found seated goes from ALIGN through APPROACH to CLOSE in one call,
    pressing on while the clamp closes; a close that ends in RETRY still squeezes that frame."""
    ctl = controller(arm)
    q = arm.home_q
    ctl.act(q, Features(True, 0.0, 30.0, 0.25), 0.0)
    qdot = ctl.act(q, Features(False), DT)
    assert ctl.state is GraspState.SEARCH and ctl.transitions[-1].reason == "wire lost"
    np.testing.assert_allclose(qdot, ctl._search_qdot(q))
    assert np.abs(qdot).max() > 0

    ctl = controller(arm, max_retries=1)
    clamp = arm.q_index["clamp"]
    qdot = ctl.act(q_with_clamp(arm, 0.0), SEATED, 0.0)
    assert [(tr.source, tr.target) for tr in ctl.transitions] == [
        (GraspState.ALIGN, GraspState.APPROACH), (GraspState.APPROACH, GraspState.CLOSE)]
    assert {tr.time_s for tr in ctl.transitions} == {0.0}
    assert qdot[clamp] == arm.velocity_limit[clamp]
    qdot = ctl.act(q_with_clamp(arm, arm.upper[clamp]), SEATED, DT)  # past the wire's stop
    assert ctl.state is GraspState.RETRY and ctl.failed_grasp == CLOSED_ON_NOTHING
    assert qdot[clamp] == arm.velocity_limit[clamp]  # that frame's command was CLOSE's


def _angle_deg(a, b):
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b),
                                              -1.0, 1.0))))


@pytest.mark.parametrize("mounted", [True, False])
def test_the_optical_axis_is_held_against_the_bases_pitch(arm, mounted):
    """A hanging robot's chassis pitches as the arm reaches out; the wire does not, and a groove
    pitched against it seats it on one roller.  Fed the IMU's pitch (here 2 degrees since the
    start, the base mounted turned 23 degrees on the chassis), the servo turns the optical axis
    back by it, about the chassis's pitch axis; a base with no mounting given (the still world)
    keeps the axis where it started in the arm's own frame."""
    yaw = 0.4
    mount = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0],
                      [0.0, 0.0, 1.0]])
    ctl = controller(arm, base_mount=mount if mounted else None)
    q = arm.home_q.copy()
    z0 = arm.T_world_camera_cv(q).rotation[:, 2]
    aligning = Features(True, 0.0, 5.0, 0.2)  # 5 px off: ALIGN, at ALIGN's distance
    pitch = np.radians(2.0)
    ctl.act(q, aligning, 0.0, base_pitch_rad=0.0)
    for k in range(1, 60):  # 3 s: the tilt rows settle as exp(-2 t)
        q = q + ctl.act(q, aligning, k * DT, base_pitch_rad=pitch) * DT
    assert ctl.state is GraspState.ALIGN
    z = arm.T_world_camera_cv(q).rotation[:, 2]
    c, s = np.cos(-pitch), np.sin(-pitch)
    unpitched = mount.T @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]) @ mount @ z0
    target = unpitched if mounted else z0
    # within 0.3 degrees: the λ row, whose 5 px here never close, shares the joints with it
    assert _angle_deg(z, target) < 0.3
    assert _angle_deg(z, z0) == pytest.approx(2.0 if mounted else 0.0, abs=0.3)


def _hand_gap(arm, q, fitting):
    """The gap along the wire between the hand and a fitting ahead of it on the +u side."""
    a, b = (np.asarray(p, dtype=float) for p in fitting)
    u = (b - a) / np.linalg.norm(b - a)
    (_, hi), _ = arm.hand_extent(q, u)
    return min(u @ a, u @ b) - hi, u


@pytest.mark.parametrize("known", [True, False])
def test_the_hand_is_kept_clear_of_a_fitting_beside_the_grasp_point(arm, known):
    """The servo's rows leave the hand's place along the wire free, and on its own the hand
    drifts there as it aligns.  With a fitting (a damper's weight) 15 mm beyond the hand along
    the wire, the controller that knows of it drives the gap out to its clearance, 20 mm, while
    it aligns; the one that does not lets it close to nothing."""
    q = arm.home_q.copy()
    for joint, value in {"shoulder_pitch": 0.3, "elbow_pitch": -1.8, "wrist_pitch": 1.5}.items():
        q[arm.q_index[joint]] = value  # the env's ready posture, the camera looking up
    T = arm.T_world_camera_cv(q)
    # the wire along the image's vertical (θ = 0), 0.2 m beyond the camera; the fitting on the
    # side the hand drifts to as it aligns
    u = T.rotation[:, 1]
    above = T.translation + 0.2 * T.rotation[:, 2]
    (_, hi), _ = arm.hand_extent(q, u)
    start = hi + 0.015 - u @ above
    fitting = (above + start * u, above + (start + 0.14) * u)
    ctl = controller(arm, fittings=(fitting,) if known else ())
    aligning = Features(True, 0.0, 25.0, 0.2)  # the wire 25 px off: ALIGN moves across it
    gaps = []
    for k in range(40):  # 2 s
        q = q + ctl.act(q, aligning, k * DT) * DT
        gaps.append(_hand_gap(arm, q, fitting)[0])
    assert ctl.state is GraspState.ALIGN
    if known:
        assert gaps[-1] == pytest.approx(ctl.clearance_m, abs=0.002)
        assert min(gaps) > 0.015
    else:
        assert gaps[-1] < 0.005


@pytest.mark.parametrize("stretched", [True, False])
def test_an_arm_near_full_stretch_moves_the_groove_along_the_wire_towards_its_shoulder(
        arm, stretched):
    """The wire is as good a grasp anywhere along the free stretch, and nearest the shoulder:
    once the elbow is within ``stretch_rad`` of straight, the servo brings the groove along the
    wire towards the shoulder (here from 43 mm out to less than half of it in 2 s, the wire along
    the image's vertical); with the elbow bent it leaves the groove's place along the wire as
    it was."""
    q = arm.home_q.copy()
    posture = [0.3, -0.05, -0.1, 0.15, 0.4] if stretched else [0.0, 0.3, -1.8, 1.5, 0.0]
    for joint, value in zip(SERVO_JOINTS, posture, strict=True):
        q[arm.q_index[joint]] = value
    ctl = controller(arm)

    def out(q):
        return abs(arm.reach_along(q, arm.T_world_camera_cv(q).rotation[:, 1])[0])

    start = out(q)
    aligning = Features(True, 0.0, 5.0, 0.25)
    for k in range(40):  # 2 s
        q = q + ctl.act(q, aligning, k * DT) * DT
    assert ctl.state is GraspState.ALIGN
    if stretched:
        assert start > 0.04 and out(q) < 0.5 * start
    else:
        assert out(q) == pytest.approx(start, abs=0.002)


@pytest.mark.parametrize("mounted", [True, False])
def test_a_base_that_moves_gets_an_approach_that_integrates_the_depths_error(arm, mounted):
    """A hanging robot's chassis pitches as the arm reaches up to the wire and takes back a
    share of each step the arm makes: the approach's depth row integrates its error there, so
    that a depth that will not close draws a faster approach, up to ``depth_sum_m`` more; a base
    that does not move (no mounting given) keeps the proportional servo."""
    # (the depth never closing here: no stall abort within the 3 s)
    ctl = controller(arm, base_mount=np.eye(3) if mounted else None, stall_s=10.0)
    q = q_with_clamp(arm, 0.0)
    for joint, value in {"shoulder_pitch": 0.3, "elbow_pitch": -1.2, "wrist_pitch": 0.9}.items():
        q[arm.q_index[joint]] = value
    stuck = Features(True, 0.0, 0.0, SEATED_M + 0.01)  # aligned, 10 mm short, and stays so

    def approach_speed(qdot):  # along the optical axis, towards the wire (m/s)
        J = arm.camera_jacobian_cv(q)
        return float((J[:3] @ qdot)[2])

    speeds = []
    for k in range(60):  # the arm moves as commanded, and the base sinks as fast
        qdot = ctl.act(q, stuck, k * DT, base_pitch_rad=0.0)
        speeds.append(approach_speed(qdot))
        q = q + qdot * DT
    assert ctl.state is GraspState.APPROACH
    assert speeds[0] > 0.005  # towards the wire from the start
    if mounted:  # grows while the error lasts, up to the integral's bound: twice the 10 mm
        assert 1.6 * speeds[0] < max(speeds) < 2.1 * speeds[0]
    else:
        assert max(speeds) < 1.05 * speeds[0]
