"""Task velocity (e.g. the camera twist) to joint velocities, with the limits always kept.

Pure maths on arrays: the caller passes the (m, n) task Jacobian (for the camera twist: the
6 x n Pinocchio frame Jacobian of the camera in LOCAL, linear rows first, in the frame the twist
is expressed in) and the limits. Nothing here knows a robot file.

Method
------
1. Per-joint velocity bounds for this control step (``joint_velocity_bounds``)::

       lo = max(-v_max, g (q_min - q) / dt),   hi = min(v_max, g (q_max - q) / dt)

   with ``0 < g <= 1`` (``limit_gain``): a joint heading for a position limit slows down so that
   ``q + qdot dt`` never passes it (g < 1 approaches it geometrically). A joint already outside
   its range may only move back in.
2. Damped least squares with adaptive damping (Nakamura and Hanafusa 1986, Maciejewski 1988):
   ``qdot = J^T (J J^T + mu^2 I)^-1 v``, ``mu^2 = (1 - (s_min / eps)^2) mu_max^2`` when the
   smallest singular value s_min of J is below ``eps`` and 0 otherwise, so far from singularities
   the solution is the pseudo-inverse one.
3. Saturation in the null space, SNS (Flacco, De Luca and Khatib 2012, Algorithm 1): while a
   joint breaks its bound, the most critical one is fixed at its bound and the task is solved
   again with the others, which take over its share of the task. When the free joints can no
   longer do the whole task (rank of their Jacobian < m), the best candidate seen is scaled down
   (``qdot = s a + b``, the largest feasible task scale s in [0, 1]); ``task_scale`` reports s.
   Direction of the task motion is kept; only its speed drops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["IkSolution", "dls_pinv", "joint_velocity_bounds", "solve_joint_velocities"]


def _vector(name: str, value, n: int | None = None, *, allow_inf: bool = False) -> np.ndarray:
    """A float vector of shape (n,); finite unless ``allow_inf`` (then only nan is refused)."""
    a = np.asarray(value, dtype=float)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if np.any(np.isnan(a)) or (not allow_inf and not np.all(np.isfinite(a))):
        what = "must not contain nan" if allow_inf else "must be finite; it contains nan or inf"
        raise ValueError(f"{name} {what}")
    return a


def dls_pinv(J, *, sigma_threshold: float = 0.05, damping_max: float = 0.05
             ) -> tuple[np.ndarray, float]:
    """Damped pseudo-inverse (n, m) of J (m, n) with adaptive damping, and the damping mu used.

    mu = 0 (the plain pseudo-inverse, rank-truncated at 1e-10 s_max) when the smallest singular
    value of J is at least ``sigma_threshold``.
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 2:
        raise ValueError(f"J must be a 2-D (m, n) array, got shape {J.shape}")
    if J.shape[1] == 0:
        return np.zeros((0, J.shape[0])), 0.0
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    k = min(J.shape)
    s_min = sv[k - 1] if J.shape[0] <= J.shape[1] else 0.0  # more rows than joints: deficient
    mu2 = 0.0
    if s_min < sigma_threshold:
        mu2 = (1.0 - (s_min / sigma_threshold) ** 2) * damping_max**2
    if mu2 > 0.0:
        inv = sv / (sv * sv + mu2)
    else:
        cutoff = 1e-10 * (sv[0] if sv.size else 0.0)
        inv = np.where(sv > cutoff, 1.0 / np.where(sv > cutoff, sv, 1.0), 0.0)
    return (Vt.T * inv) @ U.T, float(np.sqrt(mu2))


def joint_velocity_bounds(q, q_min, q_max, v_max, dt: float, *, limit_gain: float = 0.9
                          ) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (n,): the joint velocities allowed for one step of ``dt`` seconds.

    ``q + qdot dt`` stays in ``[q_min, q_max]`` for every qdot in [lo, hi], and |qdot| <= v_max.
    Unlimited joints take ``q_min = -inf``, ``q_max = inf``. A joint outside its range (which the
    caller should never let happen) gets bounds that only point back in.
    """
    q = _vector("q", q)
    n = q.shape[0]
    q_min = _vector("q_min", q_min, n, allow_inf=True)
    q_max = _vector("q_max", q_max, n, allow_inf=True)
    v_max = _vector("v_max", v_max, n)
    if np.any(q_min > q_max):
        raise ValueError("q_min must be <= q_max for every joint")
    if np.any(v_max < 0.0):
        raise ValueError("v_max must be >= 0 for every joint")
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be > 0, got {dt}")
    if not 0.0 < limit_gain <= 1.0:
        raise ValueError(f"limit_gain must be in (0, 1], got {limit_gain}")
    lo = np.maximum(-v_max, limit_gain * (q_min - q) / dt)
    hi = np.minimum(v_max, limit_gain * (q_max - q) / dt)
    # outside the range: only back in, as fast as needed (capped at v_max)
    below, above = q < q_min, q > q_max
    lo = np.where(below, np.minimum(v_max, (q_min - q) / dt), lo)
    hi = np.where(below, np.maximum(hi, lo), hi)
    hi = np.where(above, np.maximum(-v_max, (q_max - q) / dt), hi)
    lo = np.where(above, np.minimum(lo, hi), lo)
    return lo, hi


@dataclass(frozen=True)
class IkSolution:
    """Joint velocities and how they were obtained.

    qdot: (n,) joint velocities, inside the bounds. task_scale: 1 when the task is done in full
    (up to damping), below 1 when the bounds forced the whole motion down. saturated: (n,) bool,
    the joints fixed at a bound. damping: the DLS mu of the last solve. task_residual:
    ``|J qdot - v_task|``.
    """

    qdot: np.ndarray
    task_scale: float
    saturated: np.ndarray
    damping: float
    task_residual: float


def solve_joint_velocities(J, v_task, q, q_min, q_max, v_max, dt: float, *,
                           limit_gain: float = 0.9, sigma_threshold: float = 0.05,
                           damping_max: float = 0.05) -> IkSolution:
    """Joint velocities (n,) that do ``J qdot = v_task`` within the joint limits (module doc).

    J: (m, n); v_task: (m,); q, q_min, q_max, v_max: (n,); dt: the control step in s.
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or not np.all(np.isfinite(J)):
        raise ValueError(f"J must be a finite (m, n) array, got shape {J.shape}")
    m, n = J.shape
    v_task = _vector("v_task", v_task, m)
    q = _vector("q", q, n)
    lo, hi = joint_velocity_bounds(q, q_min, q_max, v_max, dt, limit_gain=limit_gain)
    qdot, scale, free, mu = _saturate_in_null_space(J, v_task, lo, hi, sigma_threshold,
                                                    damping_max)
    qdot = np.clip(qdot, lo, hi)  # rounding only: qdot is inside already
    return IkSolution(qdot=qdot, task_scale=scale, saturated=~free, damping=mu,
                      task_residual=float(np.linalg.norm(J @ qdot - v_task)))


def _scaling_interval(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
                      ) -> tuple[float, float, int]:
    """For qdot = s a + b: the interval [s_lo, s_hi] of s keeping qdot in bounds, and the joint
    that sets s_hi (-1 if none)."""
    s_lo, s_hi, critical = -np.inf, np.inf, -1
    for i in range(a.shape[0]):
        if abs(a[i]) < 1e-15:
            if b[i] > hi[i] + 1e-12 or b[i] < lo[i] - 1e-12:
                return 1.0, 0.0, i  # empty
            continue
        u, w = (hi[i] - b[i]) / a[i], (lo[i] - b[i]) / a[i]
        upper, lower = (u, w) if a[i] > 0.0 else (w, u)
        if upper < s_hi:
            s_hi, critical = upper, i
        s_lo = max(s_lo, lower)
    return s_lo, s_hi, critical


def _saturate_in_null_space(J, v_task, lo, hi, sigma_threshold, damping_max):
    """SNS for one task (Flacco, De Luca, Khatib 2012, Algorithm 1), with DLS inverses.

    Returns (qdot, task_scale, free mask, damping).
    """
    m, n = J.shape
    free = np.ones(n, dtype=bool)
    q_sat = np.zeros(n)  # velocities of the saturated joints (0 on free ones)
    best = (0.0, np.zeros(n), np.ones(n, dtype=bool), 0.0)  # zero motion is always feasible
    tol = 1e-12
    for _ in range(n + 1):
        Jf = J[:, free]
        Jf_pinv, mu = dls_pinv(Jf, sigma_threshold=sigma_threshold, damping_max=damping_max)
        a = np.zeros(n)
        a[free] = Jf_pinv @ v_task
        b = q_sat.copy()
        b[free] -= Jf_pinv @ (J @ q_sat)
        qdot = a + b
        if np.all(qdot <= hi + tol) and np.all(qdot >= lo - tol):
            return qdot, 1.0, free, mu
        s_lo, s_hi, j = _scaling_interval(a, b, lo, hi)
        s = min(s_hi, 1.0)
        if max(s_lo, 0.0) <= s and s > best[0]:
            best = (s, s * a + b, free.copy(), mu)
        if s_hi >= 1.0 or j < 0:
            # broken at s = 1 without a joint that limits s: saturate the worst one
            j = int(np.argmax(np.where(free, np.maximum(qdot - hi, lo - qdot), -np.inf)))
        q_sat[j] = hi[j] if qdot[j] > 0.5 * (lo[j] + hi[j]) else lo[j]
        free[j] = False
        if not free.any() or np.linalg.matrix_rank(J[:, free]) < m:
            break
    scale, qdot, best_free, mu = best
    return qdot, scale, best_free, mu
