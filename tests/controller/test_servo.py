"""The servo maths against independent maths: a pinhole projection written here, finite
differences of camera motions integrated with ``pin.exp6`` (twist in the camera frame, applied as
``T_world_camera * exp6(v dt)``), and a closed loop on a free-flying camera."""

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from controller import servo
from conventions import Intrinsics

INTR = Intrinsics(320, 240, 60.0)  # the hand-eye camera
F, CU, CV = INTR.f, INTR.cu, INTR.cv


# --- an independent pinhole projection of a 3-D line --------------------------------------------

def project_point(p):
    """Camera-frame point (x right, y down, z forward) to pixel (u, v)."""
    return CU + F * p[0] / p[2], CV + F * p[1] / p[2]


def project_line(point, direction):
    """(θ deg, λ px) of the 3-D line by docs/CONVENTIONS.md §1, from two projected points of it."""
    ua, va = project_point(point)
    ub, vb = project_point(point + 0.05 * direction)
    du, dv = ub - ua, vb - va
    if dv < 0.0:
        du, dv = -du, -dv
    theta_deg = math.degrees(math.atan2(-du, dv))
    u_star = ua + (CV - va) * du / dv
    return theta_deg, CU - u_star


def distance_to_line(point, direction):
    return float(np.linalg.norm(np.cross(point, direction)) / np.linalg.norm(direction))


def depth_seen_at(point, direction, x, y):
    """Depth of the point of the 3-D line that projects to normalised (x, y)."""
    # (P + t u)_x - x (P + t u)_z = 0, or the same with y: use the better-conditioned one.
    den_x = direction[0] - x * direction[2]
    den_y = direction[1] - y * direction[2]
    if abs(den_x) > abs(den_y):
        t = -(point[0] - x * point[2]) / den_x
    else:
        t = -(point[1] - y * point[2]) / den_y
    return point[2] + t * direction[2]


def tilt_of(point, direction):
    """tilt = Z0 d(1/Z)/dt along the image line, measured on the 3-D line itself."""
    theta_deg, lam = project_line(point, direction)
    rho, th = servo.line_to_rho_theta(theta_deg, lam, F)
    c, s = math.cos(th), math.sin(th)
    z0 = depth_seen_at(point, direction, rho * c, rho * s)
    h = 0.1
    z1 = depth_seen_at(point, direction, rho * c - h * s, rho * s + h * c)
    return z0 * (1.0 / z1 - 1.0 / z0) / h


def features(point, direction):
    theta_deg, lam = project_line(point, direction)
    return np.array([lam, math.radians(theta_deg), distance_to_line(point, direction)])


def moved(point, direction, twist, h):
    """The line seen from the camera after it moves by exp6(twist h) (twist in camera frame)."""
    T = pin.exp6(pin.Motion(np.asarray(twist) * h))
    R, p = T.rotation, T.translation
    return R.T @ (point - p), R.T @ direction


def numeric_rates(point, direction, twist, h=1e-6):
    fp = features(*moved(point, direction, twist, h))
    fm = features(*moved(point, direction, twist, -h))
    return (fp - fm) / (2.0 * h)


@st.composite
def wire_lines(draw, max_tilt_deg=30.0):
    """A 3-D line in front of the camera, near the optical axis, not too oblique."""
    z = draw(st.floats(0.1, 0.5))
    x = draw(st.floats(-0.4, 0.4)) * z
    y = draw(st.floats(-0.3, 0.3)) * z
    phi = math.radians(draw(st.floats(-70.0, 70.0)))
    beta = math.radians(draw(st.floats(-max_tilt_deg, max_tilt_deg)))
    direction = np.array([-math.sin(phi) * math.cos(beta), math.cos(phi) * math.cos(beta),
                          math.sin(beta)])
    point = np.array([x, y, z])
    theta_deg, lam = project_line(point, direction)
    assume(abs(theta_deg) < 80.0 and abs(lam) < 400.0)
    return point, direction


twists = st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 0.1)


# --- (θ, λ) <-> (ρ, θ_v) --------------------------------------------------------------------------

def pixel_line_of_visp(rho, theta_v):
    """(θ deg, λ px) by docs/CONVENTIONS.md §1 of ViSP's normalised line x cos th + y sin th = rho,
    from two of its points seen through the pinhole (independent of controller.servo)."""
    c, s = math.cos(theta_v), math.sin(theta_v)
    foot = np.array([rho * c, rho * s])
    d = np.array([-s, c])
    a, b = foot - 0.2 * d, foot + 0.2 * d
    du, dv = F * (b - a)
    if dv < 0.0:
        du, dv = -du, -dv
    theta_deg = math.degrees(math.atan2(-du, dv))
    u_star = (CU + F * a[0]) + (CV - (CV + F * a[1])) * du / dv
    return theta_deg, CU - u_star


@given(rho=st.floats(-1.0, 1.0), theta_v=st.floats(-1.5, 1.5))
def test_visp_line_seen_through_pixels_gives_theta_equal_and_lambda_minus_f_rho_over_cos(rho,
                                                                                       theta_v):
    theta_deg, lam = pixel_line_of_visp(rho, theta_v)
    assert theta_deg == pytest.approx(math.degrees(theta_v), abs=1e-9)
    assert lam == pytest.approx(-F * rho / math.cos(theta_v), rel=1e-9, abs=1e-7)
    assert servo.line_to_rho_theta(theta_deg, lam, F) == pytest.approx((rho, theta_v), rel=1e-9,
                                                                       abs=1e-9)


@given(theta_deg=st.floats(-89.0, 89.0), lam=st.floats(-2000.0, 2000.0))
def test_theta_lambda_round_trip(theta_deg, lam):
    rho, th = servo.line_to_rho_theta(theta_deg, lam, F)
    assert -math.pi / 2 < th < math.pi / 2
    assert pixel_line_of_visp(rho, th) == pytest.approx((theta_deg, lam), rel=1e-9, abs=1e-7)


@given(rho=st.floats(-1.0, 1.0), theta_v=st.floats(-1.55, 1.55), turns=st.integers(-3, 3))
def test_any_half_turn_of_a_visp_line_comes_back_in_the_canonical_range(rho, theta_v, turns):
    # (rho, th) and ((-1)^k rho, th + k pi) are the same line: the same (θ, λ), and
    # line_to_rho_theta gives back the form with th in (-pi/2, pi/2)
    same = pixel_line_of_visp((-1) ** turns * rho, theta_v + turns * math.pi)
    assert same == pytest.approx(pixel_line_of_visp(rho, theta_v), rel=1e-9, abs=1e-6)
    assert servo.line_to_rho_theta(*same, F) == pytest.approx((rho, theta_v), rel=1e-9,
                                                              abs=1e-9)


def test_conversions_are_vectorised():
    theta = np.array([-30.0, 0.0, 45.0])
    lam = np.array([10.0, -50.0, 120.0])
    rho, th = servo.line_to_rho_theta(theta, lam, F)
    assert rho.shape == th.shape == (3,)
    for k in range(3):
        assert (rho[k], th[k]) == servo.line_to_rho_theta(float(theta[k]), float(lam[k]), F)


# --- interaction matrices against finite differences ---------------------------------------------

@settings(max_examples=150, deadline=None)
@given(line=wire_lines(max_tilt_deg=0.0), twist=twists)
def test_frontal_line_interaction_matrix_matches_finite_differences(line, twist):
    point, direction = line
    theta_deg, lam = project_line(point, direction)
    L = servo.line_interaction_matrix(theta_deg, lam, distance_to_line(point, direction), F)
    assert L.shape == (2, 6)
    numeric = numeric_rates(point, direction, twist)[:2]
    scale = np.linalg.norm(L, axis=1) * np.linalg.norm(twist)
    assert np.all(np.abs(numeric - L @ twist) <= 1e-4 * scale), (numeric, L @ twist)


@settings(max_examples=150, deadline=None)
@given(line=wire_lines(max_tilt_deg=30.0), twist=twists)
def test_tilted_line_interaction_matrix_matches_finite_differences(line, twist):
    point, direction = line
    theta_deg, lam = project_line(point, direction)
    tau = tilt_of(point, direction)
    d = distance_to_line(point, direction)
    L = np.vstack([servo.line_interaction_matrix(theta_deg, lam, d, F, tilt=tau),
                   servo.distance_interaction_row(theta_deg, lam, F, tilt=tau)])
    numeric = numeric_rates(point, direction, twist)
    scale = np.linalg.norm(L, axis=1) * np.linalg.norm(twist)
    assert np.all(np.abs(numeric - L @ twist) <= 1e-4 * scale), (numeric, L @ twist)


@settings(max_examples=100, deadline=None)
@given(line=wire_lines(max_tilt_deg=0.0), twist=twists)
def test_distance_row_matches_finite_differences_and_ignores_rotation(line, twist):
    point, direction = line
    theta_deg, lam = project_line(point, direction)
    row = servo.distance_interaction_row(theta_deg, lam, F)
    np.testing.assert_array_equal(row[3:], 0.0)
    numeric = numeric_rates(point, direction, twist)[2]
    assert abs(numeric - row @ twist) <= 1e-4 * np.linalg.norm(twist)


@given(line=wire_lines(max_tilt_deg=30.0))
def test_matrix_does_not_depend_on_the_plane_chosen_through_the_line(line):
    point, direction = line
    theta_deg, lam = project_line(point, direction)
    rho, th = servo.line_to_rho_theta(theta_deg, lam, F)
    normal_a = np.cross(direction, np.cross(point, direction))  # plane facing the camera
    normal_b = np.cross(direction, np.array([1.0, 0.3, -0.2]))
    assume(abs(normal_b @ point) > 1e-3 * np.linalg.norm(normal_b) * np.linalg.norm(point))
    la = servo.rho_theta_interaction_matrix(rho, th, [*normal_a, -normal_a @ point])
    lb = servo.rho_theta_interaction_matrix(rho, th, [*normal_b, -normal_b @ point])
    np.testing.assert_allclose(la, lb, rtol=1e-6, atol=1e-6)


@given(theta_deg=st.floats(-80.0, 80.0), lam=st.floats(-200.0, 200.0), d=st.floats(0.05, 1.0))
def test_frontal_closed_form(theta_deg, lam, d):
    rho, th = servo.line_to_rho_theta(theta_deg, lam, F)
    z0 = d / math.sqrt(1.0 + rho * rho)
    assert servo.foot_depth_from_distance(theta_deg, lam, d, F) == pytest.approx(z0)
    t, c, s = math.tan(th), math.cos(th), math.sin(th)
    expected = np.array([
        [F / z0, F * t / z0, lam / z0, -F * t, F + lam * lam / F, -lam * t],
        [0.0, 0.0, 0.0, lam * c * c / F, lam * s * c / F, -1.0],
    ])
    np.testing.assert_allclose(servo.line_interaction_matrix(theta_deg, lam, d, F), expected,
                               rtol=1e-9, atol=1e-9)
    n = np.array([rho * c, rho * s, 1.0]) / math.sqrt(1.0 + rho * rho)
    np.testing.assert_allclose(servo.distance_interaction_row(theta_deg, lam, F),
                               [*-n, 0.0, 0.0, 0.0], atol=1e-12)


def test_aligned_wire_matrix_is_simple():
    # λ = 0, θ = 0: dλ/dt = f/Z v_x + f w_y, dθ/dt = -w_z, dd/dt = -v_z
    task = servo.WireServoTask(depth_target_m=0.08, f=F)
    L = task.jacobian(0.0, 0.0, 0.2)
    np.testing.assert_allclose(L, [[F / 0.2, 0, 0, 0, F, 0], [0, 0, 0, 0, 0, -1],
                                   [0, 0, -1, 0, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(task.error(10.0, -5.0, 0.2), [-5.0, math.radians(10.0), 0.12])


def test_task_matrix_scales_with_the_focal_length():
    # λ is in px: its row scales with f; θ's row (rad) and the distance row do not depend on f
    # at the same normalised line (λ / f fixed)
    a = servo.WireServoTask(depth_target_m=0.08, f=F).jacobian(12.0, 30.0, 0.2)
    b = servo.WireServoTask(depth_target_m=0.08, f=2 * F).jacobian(12.0, 60.0, 0.2)
    np.testing.assert_allclose(b[0], 2 * a[0], rtol=1e-12)
    np.testing.assert_allclose(b[1:], a[1:], rtol=1e-12, atol=1e-15)


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="depth_m"):
        servo.line_interaction_matrix(0.0, 0.0, -0.1, F)
    with pytest.raises(ValueError, match="theta_deg"):
        servo.line_interaction_matrix(90.0, 0.0, 0.1, F)
    with pytest.raises(ValueError, match="plane passes through the camera centre"):
        servo.rho_theta_interaction_matrix(0.1, 0.2, [1.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="plane must have shape"):
        servo.rho_theta_interaction_matrix(0.1, 0.2, [1.0, 0.0, 1.0])
    with pytest.raises(TypeError, match="f"):
        servo.WireServoTask(depth_target_m=0.08)  # the focal length has no default
    with pytest.raises(ValueError, match="f must be > 0"):
        servo.WireServoTask(depth_target_m=0.08, f=0.0)
    with pytest.raises(ValueError, match="depth_target_m must be > 0"):
        servo.WireServoTask(depth_target_m=-0.08, f=F)


# --- the servo law on the task: a free-flying camera ----------------------------------------------

LOCK_TILT = np.array([True, True, True, False, False, True])  # w_x and w_y locked
MAX_LINEAR_MPS, MAX_ANGULAR_RPS = 0.15, 1.0


def random_task_matrix(rng):
    theta_deg, lam, d = rng.uniform(-35, 35), rng.uniform(-120, 120), rng.uniform(0.12, 0.3)
    task = servo.WireServoTask(depth_target_m=0.08, f=F)
    return task.error(theta_deg, lam, d), task.jacobian(theta_deg, lam, d)


def test_the_three_features_can_be_driven_with_and_without_tilting():
    # (λ, θ, d) are independent in every start the env draws: full row rank on all six axes and
    # on the four that keep the optical axis's direction (what the grasp controller uses)
    rng = np.random.default_rng(1)
    for _ in range(50):
        _, L = random_task_matrix(rng)
        for cols in (np.ones(6, bool), LOCK_TILT):
            s = np.linalg.svd(L[:, cols] / np.linalg.norm(L[:, cols], axis=1)[:, None],
                              compute_uv=False)
            assert s[-1] > 0.05 * s[0], s


def ibvs_twist(error, L, free=None):
    """The textbook law ``v = -pinv(L) e`` on the free axes, scaled as a whole to the speed
    limits (written here, not taken from the controller)."""
    free = np.ones(6, bool) if free is None else free
    v = np.zeros(6)
    v[free] = -np.linalg.pinv(L[:, free]) @ error
    scale = min(1.0, MAX_LINEAR_MPS / max(np.linalg.norm(v[:3]), 1e-300),
                MAX_ANGULAR_RPS / max(np.linalg.norm(v[3:]), 1e-300))
    return v * scale


def wire_from_features(theta_deg, lam, d, tilt_deg):
    """A wire in the camera frame seen at (θ, λ) at distance d, tilted out of the image plane."""
    rho, th = servo.line_to_rho_theta(theta_deg, lam, F)
    c, s = math.cos(th), math.sin(th)
    z0 = d / math.sqrt(1.0 + rho * rho)
    point = z0 * np.array([rho * c, rho * s, 1.0])
    direction = np.array([-s, c, 0.0])
    # tilt it about the normal from the camera to its nearest point: the distance stays d
    axis = np.cross(direction, point / np.linalg.norm(point))
    direction = pin.exp3(axis / np.linalg.norm(axis) * math.radians(tilt_deg)) @ direction
    return point, direction


def run_free_camera(rng, *, depth_target, dt=0.05, max_steps=300, free=None):
    theta0 = rng.uniform(-35.0, 35.0)
    lam0 = rng.uniform(-120.0, 120.0)
    d0 = rng.uniform(0.12, 0.3)
    point_w, direction_w = wire_from_features(theta0, lam0, d0, rng.uniform(-5.0, 5.0))
    task = servo.WireServoTask(depth_target_m=depth_target, f=F)
    T_world_camera = pin.SE3.Identity()
    for step in range(max_steps):
        R, p = T_world_camera.rotation, T_world_camera.translation
        point, direction = R.T @ (point_w - p), R.T @ direction_w
        theta_deg, lam = project_line(point, direction)
        d = distance_to_line(point, direction)
        if abs(lam) < 1.0 and abs(theta_deg) < 0.5 and abs(d - depth_target) < 0.002:
            return step, point, direction
        v_camera = ibvs_twist(task.error(theta_deg, lam, d), task.jacobian(theta_deg, lam, d),
                              free)
        T_world_camera = T_world_camera * pin.exp6(pin.Motion(v_camera * dt))
    return None, point, direction


@pytest.mark.parametrize("free", [None, LOCK_TILT], ids=["all-axes", "no-tilt"])
def test_closed_loop_free_camera_converges_from_random_starts(free):
    rng = np.random.default_rng(20240605)
    steps = []
    for _ in range(20):
        step, point, direction = run_free_camera(rng, depth_target=0.08, free=free)
        if step is not None:
            steps.append(step)
            if free is not None:
                # no w_x, w_y: the wire's tilt out of the image plane is the start's (<= 5 deg)
                assert abs(math.degrees(math.asin(abs(direction[2])))) <= 5.0 + 1e-6
    assert len(steps) >= 19, f"converged {len(steps)} of 20"
    assert max(steps) <= 300
