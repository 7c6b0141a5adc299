"""Image-based visual servoing on the wire's image line (θ, λ) and its distance.

Pure maths: no simulator, no detector, no robot model. Arrays in, arrays out.

Conventions
-----------
Camera frame (the maths frame): x right, y down, z forward (OpenCV / ViSP). A MuJoCo camera
looks along its -z with y up; the caller converts (a rotation of pi about x).

Pinhole, no distortion, ``fx = fy = f`` in pixels, principal point at the image centre
``(cu, cv) = ((W - 1) / 2, (H - 1) / 2)`` (``conventions.Intrinsics``; the hand-eye camera:
W = 320, H = 240, fovy = 60 degrees, so ``f = (H / 2) / tan(fovy / 2) = 207.846`` px).
Normalised coordinates: ``x = (u - cu) / f``, ``y = (v - cv) / f``.

Twist: ``v_camera = (v_x, v_y, v_z, w_x, w_y, w_z)``, the velocity of the camera frame expressed
in the camera frame (Pinocchio's LOCAL, linear part first). A static point P seen from the moving
camera obeys ``dP/dt = -v - w x P``; a pose integrates as ``T_world_camera @ exp6(v_camera dt)``.

Image line, two forms
---------------------
* ViSP ``vpFeatureLine`` normal form, in normalised coordinates:
  ``x cos(th_v) + y sin(th_v) = rho``.
* The project's form (docs/CONVENTIONS.md §1): θ (degrees, in (-90, 90)), the angle of the line
  from the
  image's vertical midline, positive clockwise as displayed, ``θ = atan2(-du, dv)`` for a
  direction with ``dv > 0``; λ (px) ``= cu - u*``, u* the column where the line crosses ``v = cv``.

The relation (verified numerically in ``tests/controller/test_servo.py``, and it agrees with the
issue's statement, signs included)::

    th_v = θ (in radians)              when th_v is taken in (-pi/2, pi/2)
    rho  = -λ cos(θ) / f               λ = -f rho / cos(θ)

Why: the direction of the ViSP line is ``(-sin th_v, cos th_v)``, which has ``dv > 0`` for
``|th_v| < pi/2`` and gives ``atan2(sin th_v, cos th_v) = th_v``; the crossing with ``y = 0`` is
``x* = rho / cos th_v``, so ``u* = cu + f rho / cos th_v`` and ``λ = cu - u*``. A ViSP line with
``th_v`` outside (-pi/2, pi/2) is the same line as ``(-rho, th_v -+ pi)``. The wire's direction is
θ modulo 180 degrees; a horizontal image line (θ = ±90) has no λ.
``-λ cos θ = f rho`` is the signed distance in px of the line from the principal point.

Interaction matrix
------------------
Chaumette (2006, "Visual servo control, part I", eq. for a line) / Espiau et al. (1992): with any
plane ``A X + B Y + C Z + D = 0`` (D != 0) that contains the 3-D line, ``a = (A rho cos th + B rho
sin th + C) / D`` and ``b = (A sin th - B cos th) / D``::

    L_rho = [ a cos th,  a sin th, -a rho,  (1 + rho^2) sin th, -(1 + rho^2) cos th,  0 ]
    L_th  = [ b cos th,  b sin th, -b rho,  -rho cos th,         -rho sin th,         -1 ]

``a`` and ``b`` do not depend on which plane through the line is chosen (adding the line's
interpretation plane ``X cos th + Y sin th - rho Z = 0`` leaves them unchanged). Along the image
line ``(x, y) = rho (cos th, sin th) + t (-sin th, cos th)`` the 3-D line's inverse depth is
affine: ``1/Z(t) = -a + b t``. So with ``Z0`` the depth of the wire point seen at the foot of the
perpendicular from the principal point (t = 0) and the dimensionless *tilt*
``tau = Z0 d(1/Z)/dt``::

    a = -1 / Z0,   b = tau / Z0.

The plane used is ``-tau sin th X + tau cos th Y + Z - Z0 = 0``: the plane that contains the wire
and the image direction (cos th, sin th, 0) normal to the image line; for ``tau = 0`` (a wire
parallel to the image plane, "seen frontally", the design case of a camera looking up at an
overhead wire) it is the plane ``Z = Z0`` and ``a = -1/Z0``, ``b = 0``.

The chain rule ``dλ = -(f / cos θ) d rho - (f rho sin θ / cos^2 θ) d th`` gives, with
``x* = -λ / f`` and ``t_ = tan θ``::

    L_λ = -f [ a + b x* sin θ,  a t_ + b x* sin θ t_,  -x* (a + b x* sin θ),  t_,  -(1 + x*^2),
               -x* t_ ]

and for the frontal wire (tau = 0)::

    L_λ = [ f / Z0,  f tan θ / Z0,  λ / Z0,  -f tan θ,  f + λ^2 / f,  -λ tan θ ]
    L_θ = [ 0,       0,             0,       λ cos^2 θ / f,  λ sin θ cos θ / f,  -1 ]   (θ in rad)

Approach feature
----------------
``depth_m`` throughout is docs/CONVENTIONS.md §3's: the distance from the camera centre to the
wire's
axis. A line's distance to a point does not change when the frame rotates about that point, so::

    L_d = [ -n^T, 0, 0, 0 ]

with n the unit vector from the camera centre to the nearest point of the wire's axis; for the
frontal wire ``n = (rho cos θ, rho sin θ, 1) / sqrt(1 + rho^2)``, so ``d = Z0 sqrt(1 + rho^2)`` and
at alignment (λ = 0) ``L_d = [0, 0, -1, 0, 0, 0]``: ``dd/dt = -v_z``.

The depth comes from the gripper's rangefinders (``controller.loop.DepthFromRange``) or the
oracle; while it is unknown the controller puts a nominal depth into the matrix, which
tolerates tens of per cent of depth error.

Use
---
:class:`WireServoTask` gives the error ``s - s*`` with ``s = (λ px, θ rad, d m)`` and
``s* = (0, 0, d*)``, and its interaction matrix; ``controller.grasp`` multiplies the matrix by
the camera's frame Jacobian and solves for joint velocities within the joint limits
(``controller.ik``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "WireServoTask",
    "distance_interaction_row",
    "foot_depth_from_distance",
    "line_interaction_matrix",
    "line_plane",
    "line_to_rho_theta",
    "rho_theta_interaction_matrix",
]


def _finite(name: str, value, *, positive: bool = False) -> float:
    """One checked scalar; the message names the argument and says what is expected."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if positive and x <= 0.0:
        raise ValueError(f"{name} must be > 0, got {x}")
    return x


def _array(name: str, value, shape: tuple[int | None, ...]) -> np.ndarray:
    """A finite float array of the given shape (None: any length on that axis)."""
    a = np.asarray(value, dtype=float)
    if a.ndim != len(shape) or any(s not in (None, n) for s, n in zip(shape, a.shape,
                                                                       strict=True)):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite; it contains nan or inf")
    return a


def line_to_rho_theta(theta_deg, lambda_px, f: float):
    """(θ deg, λ px) -> ViSP (rho, th_v rad): ``th_v = radians(θ)``, ``rho = -λ cos(θ) / f``.

    Accepts scalars or arrays of the same shape; th_v is in (-pi/2, pi/2) when θ is in (-90, 90).
    """
    f = _finite("f", f, positive=True)
    th = np.radians(np.asarray(theta_deg, dtype=float))
    rho = -np.asarray(lambda_px, dtype=float) * np.cos(th) / f
    if th.ndim == 0 and rho.ndim == 0:
        return float(rho), float(th)
    return rho, th


def rho_theta_interaction_matrix(rho: float, theta_v: float, plane) -> np.ndarray:
    """(2, 6) interaction matrix of ViSP's (rho, th_v) for a line on ``plane = (A, B, C, D)``.

    Rows ``(d rho/dt, d th_v/dt)`` as linear functions of the camera twist (module docstring).
    The plane must contain the 3-D line and must not pass through the camera centre (D != 0).
    """
    rho = _finite("rho", rho)
    th = _finite("theta_v", theta_v)
    A, B, C, D = _array("plane", plane, (4,))
    if abs(D) < 1e-12:
        raise ValueError("plane passes through the camera centre (D = 0); choose another plane "
                         "containing the line")
    c, s = math.cos(th), math.sin(th)
    a = (A * rho * c + B * rho * s + C) / D
    b = (A * s - B * c) / D
    k = 1.0 + rho * rho
    return np.array([
        [a * c, a * s, -a * rho, k * s, -k * c, 0.0],
        [b * c, b * s, -b * rho, -rho * c, -rho * s, -1.0],
    ])


def _foot_and_direction(rho: float, th: float, tilt: float) -> tuple[np.ndarray, np.ndarray]:
    """The wire at unit foot depth: the point Q0 seen at the foot, and its 3-D direction D."""
    c, s = math.cos(th), math.sin(th)
    q0 = np.array([rho * c, rho * s, 1.0])
    d = np.array([-s - tilt * rho * c, c - tilt * rho * s, -tilt])
    return q0, d


def foot_depth_from_distance(theta_deg: float, lambda_px: float, depth_m: float, f: float, *,
                             tilt: float = 0.0) -> float:
    """Depth Z0 of the wire point seen at the foot of the image line, from the distance to it.

    ``depth_m`` is the distance from the camera centre to the wire's axis; for a frontal wire
    (tilt 0) ``Z0 = depth_m / sqrt(1 + rho^2)``.
    """
    rho, th = line_to_rho_theta(_finite("theta_deg", theta_deg), _finite("lambda_px", lambda_px),
                                f)
    depth = _finite("depth_m", depth_m, positive=True)
    q0, d = _foot_and_direction(rho, th, _finite("tilt", tilt))
    return depth * float(np.linalg.norm(d) / np.linalg.norm(np.cross(q0, d)))


def line_plane(theta_deg: float, lambda_px: float, depth_m: float, f: float, *,
               tilt: float = 0.0) -> np.ndarray:
    """The plane ``(A, B, C, D)`` through the wire used for the interaction matrix.

    ``(-tilt sin θ, tilt cos θ, 1, -Z0)``: it contains the wire and the image-plane direction
    normal to the image line; ``Z = Z0`` for a frontal wire. Z0 from ``foot_depth_from_distance``.
    """
    z0 = foot_depth_from_distance(theta_deg, lambda_px, depth_m, f, tilt=tilt)
    th = math.radians(theta_deg)
    return np.array([-tilt * math.sin(th), tilt * math.cos(th), 1.0, -z0])


def line_interaction_matrix(theta_deg: float, lambda_px: float, depth_m: float, f: float, *,
                            tilt: float = 0.0) -> np.ndarray:
    """(2, 6) interaction matrix of the project's line features, rows ``(dλ/dt, dθ/dt)``.

    λ in px, θ in **radians** (so dθ/dt in rad/s); columns ``(v_x, v_y, v_z, w_x, w_y, w_z)``
    of the camera twist in the camera frame. ``depth_m``: distance from the camera centre to the
    wire's axis (docs/CONVENTIONS.md §3). ``tilt``: ``Z0 d(1/Z)/dt`` along the image line's downward
    direction in normalised units; 0 for a wire parallel to the image plane (the assumption when
    the wire is seen frontally). Valid for θ in (-90, 90).
    """
    theta_deg = _finite("theta_deg", theta_deg)
    if not -90.0 < theta_deg < 90.0:
        raise ValueError(f"theta_deg must be in (-90, 90), got {theta_deg}")
    rho, th = line_to_rho_theta(theta_deg, _finite("lambda_px", lambda_px), f)
    plane = line_plane(theta_deg, lambda_px, depth_m, f, tilt=tilt)
    l_rho, l_th = rho_theta_interaction_matrix(rho, th, plane)
    c, s = math.cos(th), math.sin(th)
    l_lam = -(f / c) * l_rho - (f * rho * s / (c * c)) * l_th
    return np.vstack([l_lam, l_th])


def distance_interaction_row(theta_deg: float, lambda_px: float, f: float, *,
                             tilt: float = 0.0) -> np.ndarray:
    """(6,) interaction row of the distance to the wire's axis: ``[-n, 0, 0, 0]``.

    n is the unit vector from the camera centre to the nearest point of the axis, found from the
    image line and the tilt (it does not depend on the distance itself).
    """
    rho, th = line_to_rho_theta(_finite("theta_deg", theta_deg), _finite("lambda_px", lambda_px),
                                f)
    q0, d = _foot_and_direction(rho, th, _finite("tilt", tilt))
    nearest = q0 - (q0 @ d) / (d @ d) * d
    n = nearest / np.linalg.norm(nearest)
    return np.concatenate([-n, np.zeros(3)])


@dataclass(frozen=True)
class WireServoTask:
    """The servo task on ``s = (λ px, θ rad, d m)`` with ``s* = (0, 0, depth_target_m)``.

    ``error()`` and ``jacobian()`` take the features as the detector and the depth source give
    them (θ in degrees); slice ``[:2]`` of both for alignment without approach. ``f`` is the
    camera's focal length in px; ``tilt`` the assumed tilt of the wire (0: parallel to the
    image plane).
    """

    depth_target_m: float
    f: float
    tilt: float = 0.0

    def __post_init__(self) -> None:
        _finite("depth_target_m", self.depth_target_m, positive=True)
        _finite("f", self.f, positive=True)
        _finite("tilt", self.tilt)

    def error(self, theta_deg: float, lambda_px: float, depth_m: float) -> np.ndarray:
        """(3,) ``s - s*`` = (λ px, θ rad, depth_m - depth_target_m)."""
        return np.array([_finite("lambda_px", lambda_px),
                         math.radians(_finite("theta_deg", theta_deg)),
                         _finite("depth_m", depth_m, positive=True) - self.depth_target_m])

    def jacobian(self, theta_deg: float, lambda_px: float, depth_m: float) -> np.ndarray:
        """(3, 6) interaction matrix: rows dλ/dt, dθ/dt (rad/s), dd/dt."""
        l_line = line_interaction_matrix(theta_deg, lambda_px, depth_m, self.f, tilt=self.tilt)
        l_d = distance_interaction_row(theta_deg, lambda_px, self.f, tilt=self.tilt)
        return np.vstack([l_line, l_d])
