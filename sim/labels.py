"""Ground truth: the wire's image line (θ, λ), its apparent width and its depth.

Everything here is plain geometry (docs/CONVENTIONS.md §1).  Camera frames follow the vision
convention:
x right, y down, z forward; a point X_c projects to u = cu + f x/z, v = cv + f y/z with
(cu, cv) = ((W - 1) / 2, (H - 1) / 2).  MuJoCo's camera looks along its -z with y up; use
:func:`mujoco_to_cv` to convert its orientation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conventions import NO_WIRE_LAMBDA_PX, NO_WIRE_THETA_DEG, R_MUJOCO_CV, Intrinsics, theta_lambda

__all__ = [
    "MIN_VISIBLE_PX",
    "LineLabel",
    "mujoco_to_cv",
    "image_line_of_axis",
    "theta_lambda_from_image_line",
    "wire_line_label",
    "oracle_label",
]

MIN_VISIBLE_PX = 200  # a frame has a wire when at least this many wire pixels are visible


@dataclass(frozen=True)
class LineLabel:
    in_front: bool
    theta_deg: float
    lambda_px: float
    width_px: float
    depth_m: float


def mujoco_to_cv(xmat: np.ndarray) -> np.ndarray:
    """World-from-camera rotation in the CV convention from MuJoCo's ``cam_xmat`` (3x3)."""
    return np.asarray(xmat, dtype=float).reshape(3, 3) @ R_MUJOCO_CV


def image_line_of_axis(point_c: np.ndarray, direction_c: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Homogeneous pixel line (a, b, c), a u + b v + c = 0, of a 3-D line in camera coordinates.

    The line and the camera centre span a plane with normal n = p x d; its image is n in
    normalised coordinates, K^-T n in pixels.
    """
    n = np.cross(point_c, direction_c)
    line = np.linalg.solve(K.T, n)
    return line / np.linalg.norm(line[:2])


def theta_lambda_from_image_line(line: np.ndarray, intr: Intrinsics) -> tuple[float, float]:
    """(θ in degrees, λ in px) of the pixel line (a, b, c) (``conventions.theta_lambda``).

    Its direction is (du, dv) = (b, -a) and it crosses the centre row at u* = -(b cv + c) / a.
    A horizontal line (a = 0) has no θ in (-90, 90) nor a crossing of the centre row:
    (nan, nan).
    """
    a, b, c = (float(x) for x in line)
    if abs(a) < 1e-12:
        return float("nan"), float("nan")
    u_star = -(b * intr.cv + c) / a
    return theta_lambda((u_star, intr.cv), (b, -a), intr.width, intr.height)


def wire_line_label(
    T_world_camera_cv: np.ndarray,
    axis_point_w: np.ndarray,
    axis_dir_w: np.ndarray,
    radius_m: float,
    intr: Intrinsics,
) -> LineLabel:
    """θ, λ, apparent width and depth of a cylindrical wire seen by a CV-convention camera.

    T_world_camera_cv: 4x4 pose of the camera in the world.  The width is the wire's thickness in
    pixels measured perpendicular to its image line where that line crosses the centre row: the
    distance between the images of the two planes through the camera centre tangent to the
    cylinder.  The depth is the distance from the camera centre to the wire's axis.
    """
    R = T_world_camera_cv[:3, :3]
    t = T_world_camera_cv[:3, 3]
    p = R.T @ (np.asarray(axis_point_w, float) - t)
    d = R.T @ np.asarray(axis_dir_w, float)
    d = d / np.linalg.norm(d)
    p_perp = p - (p @ d) * d
    depth = float(np.linalg.norm(p_perp))
    line = image_line_of_axis(p, d, intr.K)
    theta, lam = theta_lambda_from_image_line(line, intr)
    # The centre-row crossing must be in front of the camera: back-project it onto the axis.
    in_front = bool(np.isfinite(theta))
    width = float("nan")
    if in_front:
        u_star = intr.cu - lam
        ray = np.linalg.solve(intr.K, np.array([u_star, intr.cv, 1.0]))
        # Closest point of the axis to this ray: solve for s, r in p + s d ~ r ray.
        A = np.stack([d, -ray], axis=1)
        _, r = np.linalg.lstsq(A, -p, rcond=None)[0]
        in_front = r > 0
        if in_front and radius_m < depth:
            e1 = p_perp / depth
            e2 = np.cross(d, e1)
            ca = radius_m / depth
            sa = np.sqrt(1 - ca**2)
            us = []
            for sign in (1.0, -1.0):
                n = sign * ca * e1 + sa * e2
                ln = np.linalg.solve(intr.K.T, n)
                ln = ln / np.linalg.norm(ln[:2])
                # Signed distance of the centre-row crossing point from this tangent line.
                us.append(abs(ln @ np.array([u_star, intr.cv, 1.0])))
            width = float(us[0] + us[1])
    return LineLabel(in_front, theta, lam, width, depth)


def oracle_label(lab: LineLabel, visible_px: int) -> dict:
    """The frame's wire label from its line label and its visible wire pixels
    (docs/CONVENTIONS.md §1):
    a wire when the line's centre-row crossing is in front of the camera, at least
    ``MIN_VISIBLE_PX`` wire pixels are visible and the line is not horizontal; otherwise the
    no-wire values."""
    has = bool(lab.in_front and visible_px >= MIN_VISIBLE_PX and abs(lab.theta_deg) < 90)
    return {
        "has_wire": int(has),
        "theta_deg": float(lab.theta_deg) if has else NO_WIRE_THETA_DEG,
        "lambda_px": float(lab.lambda_px) if has else NO_WIRE_LAMBDA_PX,
        "width_px": float(lab.width_px) if has else 0.0,
    }
