"""The grasp state machine: from the wire's image line (θ, λ) and a depth to joint velocities.

States: SEARCH (no wire in view: sweep the base yaw), ALIGN (servo λ and θ to zero at constant
depth), APPROACH (servo λ, θ and the depth to a little inside the seated depth, so the wire
presses into the groove), CLOSE (close the clamp), VERIFY (hold it closed while the env checks
the grasp), then RETRY (back off and align again) or ABORT.  Every transition is logged with its
reason.

The servo runs in feature space: the task Jacobian is the interaction matrix of (λ, θ, d)
(:mod:`controller.servo`) times the camera's frame Jacobian (Pinocchio, LOCAL, CV convention),
plus two rows that keep the optical axis at its start direction (the wire stays parallel to
the image plane, as a seated wire must), solved by damped least squares within the joint
position and velocity limits (:mod:`controller.ik`).  The depth is the distance to the wire's
axis: the oracle's, or from the wire's apparent width when a detector drives (see
:func:`controller.servo.depth_from_width`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .arm import SERVO_JOINTS, ArmModel
from .ik import solve_joint_velocities
from .servo import WireServoTask

__all__ = ["GraspState", "GraspController", "Transition", "Features"]


class GraspState(enum.Enum):
    SEARCH = "search"
    ALIGN = "align"
    APPROACH = "approach"
    CLOSE = "close"
    VERIFY = "verify"
    RETRY = "retry"
    ABORT = "abort"


@dataclass(frozen=True)
class Features:
    """What the controller sees of the wire in one frame."""

    found: bool
    theta_deg: float = 0.0
    lambda_px: float = 1000.0
    depth_m: float = float("nan")


@dataclass(frozen=True)
class Transition:
    time_s: float
    source: GraspState
    target: GraspState
    reason: str


@dataclass
class GraspController:
    """One episode's controller; ``act(q, features, t)`` gives joint velocities (rad/s)."""

    arm: ArmModel
    seated_depth_m: float
    dt: float = 0.05
    gains: tuple[float, ...] = (1.2, 1.2, 1.0, 2.0, 2.0)  # λ, θ, d, tilt x, tilt y (1/s)
    speed_fraction: float = 0.5  # of the joint velocity limits, while servoing
    press_m: float = 0.003  # the approach target lies this far inside the seated depth
    align_px: float = 6.0
    align_deg: float = 2.0
    close_px: float = 4.0
    close_deg: float = 1.5
    close_depth_m: float = 0.004
    realign_px: float = 12.0
    verify_s: float = 1.5
    max_retries: int = 2
    search_speed: float = 0.4  # rad/s of the base yaw sweep
    search_span_rad: float = 0.8
    transitions: list[Transition] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.state = GraspState.ALIGN
        self._since = 0.0
        self._retries = 0
        self._q0: np.ndarray | None = None
        self._R0: np.ndarray | None = None
        self._sweep = 1.0
        self._servo = np.array([self.arm.q_index[j] for j in SERVO_JOINTS])
        self._clamp = self.arm.q_index["clamp"]

    def _go(self, target: GraspState, t: float, reason: str) -> None:
        if target is not self.state:
            self.transitions.append(Transition(t, self.state, target, reason))
            self.state = target
            self._since = t

    def _servo_qdot(self, q: np.ndarray, f: Features, depth_target: float | None) -> np.ndarray:
        a = self.arm
        task = WireServoTask(depth_target_m=depth_target if depth_target else f.depth_m)
        e = task.error(f.theta_deg, f.lambda_px, f.depth_m)
        L = task.jacobian(f.theta_deg, f.lambda_px, f.depth_m)
        Jc = a.camera_jacobian_cv(q)[:, self._servo]
        z_des = a.T_world_camera_cv(q).rotation.T @ self._R0[:, 2]
        tilt = np.array([-z_des[1], z_des[0]])
        # λ in normalised image units (λ / f) so that every row is O(1) per metre or radian and
        # the damped least squares weighs them alike.
        scale = np.array([1.0 / task.f, 1.0, 1.0])[:, None]
        Js = np.vstack([scale * (L @ Jc), Jc[3:5]])
        v = -np.asarray(self.gains) * np.concatenate([scale[:, 0] * e, -tilt])
        sol = solve_joint_velocities(Js, v, q[self._servo], a.lower[self._servo],
                                     a.upper[self._servo],
                                     a.velocity_limit[self._servo] * self.speed_fraction, self.dt)
        qdot = np.zeros(a.nv)
        qdot[self._servo] = sol.qdot
        return qdot

    def act(self, q: np.ndarray, f: Features, t: float) -> np.ndarray:
        """Joint velocities for this frame (the clamp's included), and state updates."""
        q = np.asarray(q, dtype=float)
        if self._q0 is None:
            self._q0 = q.copy()
            self._R0 = self.arm.T_world_camera_cv(q).rotation
            if not f.found:
                self._go(GraspState.SEARCH, t, "no wire in view at the start")
        s = self.state
        qdot = np.zeros(self.arm.nv)
        if s in (GraspState.ALIGN, GraspState.APPROACH) and not f.found:
            self._go(GraspState.SEARCH, t, "wire lost")
            s = self.state
        if s is GraspState.SEARCH:
            if f.found:
                self._go(GraspState.ALIGN, t, "wire found")
                return qdot
            yaw = self.arm.q_index["base_yaw"]
            if abs(q[yaw] - self._q0[yaw]) > self.search_span_rad:
                self._sweep = -np.sign(q[yaw] - self._q0[yaw])
            qdot[yaw] = self._sweep * self.search_speed
            return qdot
        if s is GraspState.ALIGN:
            if abs(f.lambda_px) < self.align_px and abs(f.theta_deg) < self.align_deg:
                self._go(GraspState.APPROACH, t,
                         f"aligned: lambda {f.lambda_px:.1f} px, theta {f.theta_deg:.1f} deg")
                s = self.state
            else:
                return self._servo_qdot(q, f, None)
        if s is GraspState.APPROACH:
            if abs(f.lambda_px) > self.realign_px:
                self._go(GraspState.ALIGN, t, f"drifted: lambda {f.lambda_px:.1f} px")
                return self._servo_qdot(q, f, None)
            if (abs(f.depth_m - self.seated_depth_m) < self.close_depth_m
                    and abs(f.lambda_px) < self.close_px and abs(f.theta_deg) < self.close_deg):
                self._go(GraspState.CLOSE, t, f"seated: depth {f.depth_m * 1000:.1f} mm")
                s = self.state
            else:
                return self._servo_qdot(q, f, self.seated_depth_m - self.press_m)
        if s is GraspState.CLOSE:
            qdot[self._clamp] = self.arm.velocity_limit[self._clamp]
            if q[self._clamp] > 0.9 * self.arm.upper[self._clamp]:
                self._go(GraspState.VERIFY, t, "clamp closed")
            return qdot
        if s is GraspState.VERIFY:
            qdot[self._clamp] = self.arm.velocity_limit[self._clamp]  # keep squeezing
            if t - self._since > self.verify_s:
                if self._retries < self.max_retries:
                    self._retries += 1
                    self._go(GraspState.RETRY, t, "grasp not confirmed: opening to retry")
                else:
                    self._go(GraspState.ABORT, t, "grasp not confirmed after retries")
            return qdot
        if s is GraspState.RETRY:
            qdot[self._clamp] = -self.arm.velocity_limit[self._clamp]
            if q[self._clamp] < 0.05:
                self._go(GraspState.ALIGN, t, "clamp open again")
            return qdot
        return qdot  # ABORT: stand still
