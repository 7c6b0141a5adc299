"""Damped least squares with limits, on random Jacobians (no robot file)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller import ik

seeds = st.integers(0, 2**32 - 1)


def well_conditioned(rng, m=6, n=7, sigma=(0.3, 2.0)):
    """A random (m, n) Jacobian with singular values in ``sigma``."""
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    S = np.zeros((m, n))
    S[:, :m] = np.diag(rng.uniform(*sigma, size=m))
    return U @ S @ V.T


def wide_limits(n):
    return -np.full(n, 10.0), np.full(n, 10.0), np.full(n, 100.0)


@settings(max_examples=50)
@given(seed=seeds, n=st.integers(6, 9))
def test_dls_equals_pseudo_inverse_far_from_singularities(seed, n):
    rng = np.random.default_rng(seed)
    J = well_conditioned(rng, 6, n)
    v = rng.normal(size=6)
    sol = ik.solve_joint_velocities(J, v, np.zeros(n), *wide_limits(n), dt=0.05)
    np.testing.assert_allclose(sol.qdot, np.linalg.pinv(J) @ v, rtol=1e-9, atol=1e-12)
    assert sol.damping == 0.0 and sol.task_scale == 1.0 and not sol.saturated.any()
    assert sol.task_residual < 1e-9


def test_dls_is_damped_and_bounded_at_a_singularity():
    rng = np.random.default_rng(3)
    J = well_conditioned(rng, 6, 7)
    U, s, Vt = np.linalg.svd(J)
    s[-1] = 1e-6  # nearly singular
    J = U @ np.diag(s) @ Vt[:6]
    pinv, mu = ik.dls_pinv(J)
    assert mu == pytest.approx(0.05, rel=1e-6)
    assert np.linalg.norm(pinv, 2) <= 1.0 / (2.0 * mu) + 1e-9  # max of s / (s^2 + mu^2)
    pinv_far, mu_far = ik.dls_pinv(well_conditioned(rng, 6, 7))
    assert mu_far == 0.0


def random_state(rng, n=7):
    q_min = rng.uniform(-3.0, -0.5, n)
    q_max = rng.uniform(0.5, 3.0, n)
    q = rng.uniform(q_min, q_max)
    # some joints right at or next to a limit
    near = rng.random(n) < 0.3
    q[near] = np.where(rng.random(near.sum()) < 0.5, q_min[near], q_max[near]) + \
        rng.uniform(-1e-3, 1e-3, near.sum())
    q = np.clip(q, q_min, q_max)
    v_max = rng.uniform(0.5, 2.0, n)
    return q, q_min, q_max, v_max


@settings(max_examples=200)
@given(seed=seeds, speed=st.floats(0.01, 50.0))
def test_limits_are_never_exceeded(seed, speed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(6, 9))
    J = well_conditioned(rng, 6, n, sigma=(0.01, 2.0))
    q, q_min, q_max, v_max = random_state(rng, n)
    v = rng.normal(size=6) * speed
    dt = 0.05
    sol = ik.solve_joint_velocities(J, v, q, q_min, q_max, v_max, dt)
    assert np.all(np.abs(sol.qdot) <= v_max + 1e-12)
    q_next = q + sol.qdot * dt
    assert np.all(q_next >= q_min - 1e-12) and np.all(q_next <= q_max + 1e-12)
    assert 0.0 <= sol.task_scale <= 1.0
    if sol.task_scale < 1.0 and sol.damping == 0.0:
        # scaled, not distorted: the task motion keeps its direction
        np.testing.assert_allclose(J @ sol.qdot, sol.task_scale * v, atol=1e-8 * speed + 1e-10)


def test_velocity_towards_a_near_limit_is_slowed_to_land_inside():
    n = 3
    J = np.eye(n)
    q_min, q_max, v_max = -np.ones(n), np.ones(n), np.full(n, 2.0)
    q = np.array([0.99, -0.995, 0.0])
    dt = 0.05
    sol = ik.solve_joint_velocities(J, np.array([1.0, -1.0, 0.5]), q, q_min, q_max, v_max, dt)
    lo, hi = ik.joint_velocity_bounds(q, q_min, q_max, v_max, dt)
    np.testing.assert_allclose(hi[0], 0.9 * 0.01 / dt)
    np.testing.assert_allclose(lo[1], -0.9 * 0.005 / dt)
    assert np.all(q + sol.qdot * dt <= q_max) and np.all(q + sol.qdot * dt >= q_min)
    # no redundancy: the whole motion is scaled so that its direction is kept
    assert sol.task_scale == pytest.approx(min(hi[0] / 1.0, lo[1] / -1.0))
    np.testing.assert_allclose(sol.qdot, sol.task_scale * np.array([1.0, -1.0, 0.5]))
    # away from the limit, freely
    sol = ik.solve_joint_velocities(J, np.array([-1.0, 1.0, 0.5]), q, q_min, q_max, v_max, dt)
    np.testing.assert_allclose(sol.qdot, [-1.0, 1.0, 0.5])


def test_redundant_joints_take_over_from_a_saturated_one():
    # two joints drive the same task direction; one is at its limit, the other does the task
    J = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    q = np.array([1.0, 0.0, 0.0])
    sol = ik.solve_joint_velocities(J, np.array([0.4, 0.1]), q, -np.ones(3), np.ones(3),
                                    np.ones(3), 0.05)
    assert sol.task_scale == 1.0 and sol.saturated.tolist() == [True, False, False]
    np.testing.assert_allclose(sol.qdot, [0.0, 0.4, 0.1], atol=1e-12)


def test_unlimited_joints_and_bad_arguments():
    lo, hi = ik.joint_velocity_bounds([0.0, 5.0], [-np.inf, -np.inf], [np.inf, np.inf],
                                      [1.0, 2.0], 0.05)
    np.testing.assert_array_equal(lo, [-1.0, -2.0])
    np.testing.assert_array_equal(hi, [1.0, 2.0])
    # outside its range a joint may only move back in
    lo, hi = ik.joint_velocity_bounds([1.2], [-1.0], [1.0], [1.0], 0.05)
    assert hi[0] < 0.0 and lo[0] == -1.0
    with pytest.raises(ValueError, match="q_max must have shape"):
        ik.joint_velocity_bounds([0.0, 0.0], [0.0, 0.0], [1.0], [1.0, 1.0], 0.05)
    with pytest.raises(ValueError, match="v_task must have shape"):
        ik.solve_joint_velocities(np.eye(3), np.zeros(2), np.zeros(3), -np.ones(3), np.ones(3),
                                  np.ones(3), 0.05)
    with pytest.raises(ValueError, match="dt must be > 0"):
        ik.joint_velocity_bounds([0.0], [-1.0], [1.0], [1.0], 0.0)
