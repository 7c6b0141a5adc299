"""The grasp state machine: from the wire's image line (θ, λ) and a depth to joint velocities.

States: SEARCH (no wire in view: back off along the optical axis, then sweep the camera sideways
along its image x axis, out to +-search_span_m and back), ALIGN (servo λ and θ to zero with the
wire at least ``align_depth_m`` away: the open clamp lever stands 0.18 m out from the camera, to
the side, and must not sweep into the wire), APPROACH (servo λ, θ and the depth to a little
inside the seated depth, so the wire presses into the groove), CLOSE (close the clamp until it
is closed on the wire: the robot model's ``clamp_closed_rad``, the env's own threshold), VERIFY
(hold it closed while the env checks the grasp), then RETRY (open and align again) or ABORT.
A close fails as "closed on nothing" (the clamp went past the wire's stop) or "not seated" (it
stopped short of it, or the env did not confirm the grasp in ``verify_s``).
Every transition is logged with its reason.  While a detector's track is held (no fresh
measurement) the arm stands still; ALIGN or APPROACH that stop making progress end in ABORT
("limit reached": a joint limit, a self-collision or the arm's reach).

The servo runs in feature space: the task Jacobian is the interaction matrix of (λ, θ, d)
(:mod:`controller.servo`) times the camera's frame Jacobian (Pinocchio, LOCAL, CV convention),
plus two rows that keep the optical axis at its start direction (the wire stays parallel to
the image plane, as a seated wire must; when the arm's base can pitch, as a hanging robot's
chassis does, the start direction is held against the base's pitch from the IMU: the wire does
not pitch with it, and a groove pitched against the wire seats it on one roller; and there
the approach's depth row integrates its error, as the chassis takes back a share of each step
the arm makes), solved by damped least squares within the joint position and velocity limits
(:mod:`controller.ik`).  These rows leave the hand's place along the wire free; a row for it
joins them when it matters (:meth:`GraspController._along_wire`): the hand kept
``clearance_m`` clear of the fittings beside the grasp point (the env's ``info["fittings"]``)
and, once the arm nears full stretch, the groove brought along the wire towards the shoulder.
A joint can also be stopped well inside its range by a stop the arm model does not know (the
palm against the forearm): the controller
integrates the velocities it sends into the commanded position, and a joint that falls
``blocked_lag_rad`` behind it is taken as blocked that way: it may not move further into the
stop, its command is drawn back to just ahead of it, and when the task (as many rows as servo
joints) cannot be done in full without it, the free joints do λ, θ and the depth first and as
much of the tilt as they have left (rather than the task scaled down towards a standstill, or a
motion planned for a joint that does not move).  The depth is the distance to the wire's
axis: the oracle's, or, when a detector drives, the gripper's rangefinders' (the nearest hit
that can be the wire's, plus a wire radius: :class:`controller.loop.DepthFromRange`); while no
beam sees the wire the depth is held and ``nominal_depth_m`` stands in for it in the interaction
matrix.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from conventions import NO_WIRE_LAMBDA_PX, NO_WIRE_THETA_DEG

from .arm import SERVO_JOINTS, ArmModel
from .ik import solve_joint_velocities
from .servo import WireServoTask

__all__ = ["GraspState", "GraspController", "Transition", "Features", "CLOSED_ON_NOTHING",
           "NOT_SEATED"]

CLOSED_ON_NOTHING = "closed on nothing"  # the clamp went past the wire's stop
NOT_SEATED = "not seated"  # the clamp closed on the wire but the grasp was not confirmed


def _prioritised(J: np.ndarray, v: np.ndarray, n_first: int = 3) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """A square task (n, n) for the n columns of ``J`` (m, n), n < m: the first ``n_first`` rows
    (or the first n), then the combinations of the remaining rows that move most in what the
    first leave free (the leading singular directions of their Jacobian in that null space)."""
    m, n = J.shape
    k = min(n_first, n)
    J1, v1 = J[:k], v[:k]
    if k == n:
        return J1, v1
    N = np.eye(n) - np.linalg.pinv(J1) @ J1
    U, _, _ = np.linalg.svd(J[k:] @ N, full_matrices=False)
    Ur = U[:, :n - k]
    return np.vstack([J1, Ur.T @ J[k:]]), np.concatenate([v1, Ur.T @ v[k:]])


class _HandOn(enum.Enum):
    """A state handler's answer when it has moved to another state whose handler must run on the
    same frame (ALIGN aligned goes on to APPROACH, APPROACH seated goes on to CLOSE)."""

    HAND_ON = "run the new state's handler now"


_HAND_ON = _HandOn.HAND_ON
_Handled = np.ndarray | _HandOn  # a state handler's answer: joint velocities, or _HAND_ON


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
    theta_deg: float = NO_WIRE_THETA_DEG
    lambda_px: float = NO_WIRE_LAMBDA_PX
    depth_m: float = float("nan")
    fresh: bool = True  # measured on this frame (False: a tracker's held estimate)


@dataclass(frozen=True)
class Transition:
    time_s: float
    source: GraspState
    target: GraspState
    reason: str


@dataclass
class GraspController:
    """One episode's grasp controller: ``act(q, features, t)`` gives joint velocities (rad/s).

    Each call runs the checks common to every state (an unknown depth replaced by
    ``nominal_depth_m``, the start pose taken on the first call, a wire lost in ALIGN or
    APPROACH, the count of fresh detections, a held estimate standing still), then the current
    state's handler (``_on_search``, ``_on_align``, ... in ``_HANDLERS``).  A handler returns
    the joint velocities, or ``_HAND_ON`` when it moved to a state whose handler must run on the
    same frame: ALIGN, aligned, goes on into APPROACH, and APPROACH, seated, into CLOSE.  Every
    transition is appended to ``transitions``.

    Parameters
    ----------
    arm : ArmModel
        The arm's kinematic model (joint limits, camera Jacobian, the clamp's closed angle).
    seated_depth_m : float
        Camera-to-wire distance with the wire down in the groove (the env's
        ``seated_depth_m``).
    dt : float
        Control period (s): each command is taken to be applied for this long.

    Other Parameters
    ----------------
    gains, speed_fraction, align_px, ... : optional keyword arguments
        The remaining fields (gains, tolerances, timeouts, the search's sweep, the blocked
        joint's thresholds), each described where it is defined.

    Attributes
    ----------
    state : GraspState
        The current state (ALIGN at the start).
    transitions : list of Transition
        Every state change, with its time and reason.
    limit_reached : bool
        ALIGN or APPROACH stalled (a joint limit, a self-collision or the arm's reach).
    failed_grasp : str or None
        Why the last close failed (``CLOSED_ON_NOTHING`` or ``NOT_SEATED``).
    saw_wire : bool
        The wire was reported at least once.

    Examples
    --------
    With the wire already aligned and pressed into the open clamp's groove, one call goes from
    ALIGN through APPROACH to CLOSE and starts closing the clamp:

    >>> from controller.arm import ArmModel
    >>> from controller.grasp import Features, GraspController
    >>> arm = ArmModel()
    >>> ctl = GraspController(arm, seated_depth_m=0.1, dt=0.05)
    >>> q = arm.home_q.copy()
    >>> q[arm.q_index["clamp"]] = 0.0  # the clamp open
    >>> seated = Features(True, theta_deg=0.0, lambda_px=0.0, depth_m=0.1)
    >>> qdot = ctl.act(q, seated, 0.0)
    >>> [(tr.source.value, tr.target.value) for tr in ctl.transitions]
    [('align', 'approach'), ('approach', 'close')]
    >>> bool(qdot[arm.q_index["clamp"]] > 0)
    True
    """

    arm: ArmModel
    seated_depth_m: float
    dt: float = 0.05
    # Feature-space gains (1/s) of λ, θ, d and the two tilt rows: each error decays about as
    # exp(-gain t), so λ and θ settle in about 2.5 s and the tilt, which must stay put while the
    # arm moves, twice as fast.
    gains: tuple[float, ...] = (1.2, 1.2, 1.0, 2.0, 2.0)
    speed_fraction: float = 0.5  # of the joint velocity limits while servoing: smooth, no jerk
    press_m: float = 0.003  # the approach target lies this far inside the seated depth
    align_px: float = 4.0  # ALIGN ends within this λ (px) ...
    align_deg: float = 1.5  # ... and this θ: close enough for the approach to finish the job
    close_px: float = 2.0  # seated, CLOSE starts within this λ (px) and θ: the groove's 3 mm
    close_deg: float = 1.0  # and 3 deg seat tolerance, with margin for the detector's error
    close_depth_m: float = 0.0015  # "pressed in": the depth within this of the seated depth
    realign_px: float = 12.0  # APPROACH falls back to ALIGN when λ drifts past this
    verify_s: float = 1.5  # VERIFY waits this long for the env to confirm the grasp (0.5 s)
    max_retries: int = 2  # RETRY at most this often, then ABORT
    search_speed: float = 0.1  # m/s of the camera's sideways sweep while searching
    search_span_m: float = 0.22  # the sweep reaches this far either side of the start
    search_backoff_m: float = 0.06  # SEARCH first backs off this far along the optical axis
    align_depth_m: float = 0.2  # ALIGN keeps the wire at least this far (clear of the lever)
    align_stall_s: float = 4.0  # ALIGN gives up when it has not improved for this long
    nominal_depth_m: float = 0.2  # in the interaction matrix while the depth is unknown
    confirm_frames: int = 3  # SEARCH ends after this many fresh detections in a row
    seat_wait_s: float = 1.0  # pressed in this long, CLOSE accepts twice the line tolerances
    stall_s: float = 2.0  # APPROACH gives up when the depth has not shrunk by stall_m in this
    stall_m: float = 0.001
    # ... unless the wire is nearer the seat than the groove is deep (its rollers' flanges
    # 26 mm, their bottom 18 mm in radius) and on the line within twice the close tolerances:
    # the wire is then between the flanges, and the clamp's pinch roller closing on it presses
    # it down (what stops such an approach is the wire's give or the base's: a vibrating wire
    # hammering the rollers, the chassis pitching under the push)
    mouth_m: float = 0.008
    close_timeout_s: float = 2.0  # CLOSE takes 0.8 s to the stop; longer: stopped short
    clamp_past_rad: float = 0.03  # within this of the joint's end the clamp closed on nothing
    clamp_open_rad: float = 0.05  # RETRY realigns once the clamp is open to within this
    backoff_gain: float = 2.0  # 1/s of SEARCH's back-off along the optical axis
    backoff_done_m: float = 0.01  # the sweep starts once the back-off is within this
    align_cost_px_per_deg: float = 10.0  # ALIGN's progress: |λ| + this x |θ| (px)
    align_progress_px: float = 1.0  # ... counts as progress when it drops by this much
    retreat_margin_m: float = 0.01  # ALIGN backs off first when nearer than align_depth - this
    retreat_progress_m: float = 0.003  # a back-off that gains less than this is not headway
    # A joint whose commanded position (the integral of the velocities sent) runs this far ahead
    # of where it is has met a stop the arm model does not know (the palm against the forearm,
    # well inside the wrist's range): its actuator is at its force limit.  Moving 0.05 rad/s
    # behind a saturated 8 N m wrist servo (kp 200) lags 0.04 rad; free motion lags < 0.03.
    blocked_lag_rad: float = 0.06
    blocked_hold_rad: float = 0.02  # a blocked joint's command is drawn back to this far ahead
    blocked_release_rad: float = 0.01  # ... and it is free again once it lags less than this
    # The arm's base's orientation on a chassis that can pitch (3x3, the chassis's frame from
    # the base's; a hanging robot's ``info["arm_mount_quat"]``); None: a base that does not.
    base_mount: np.ndarray | None = None
    # With a base that moves (``base_mount`` given), the approach's depth row also integrates
    # its error (1/s), the integral's share kept within ``depth_sum_m``: the chassis sinks as
    # the arm reaches out, and takes back a share of each step the arm makes
    depth_ki: float = 1.0
    depth_sum_m: float = 0.01
    # The fittings beside the grasp point, each as the two ends (base frame, m) of the stretch
    # of the wire's axis it stands on (the env's ``info["fittings"]``): the servo keeps the
    # hand ``clearance_m`` clear of each along the wire, driving the gap back at ``clear_gain``
    # (1/s) once it is less; empty: the controller knows of none.
    fittings: tuple = ()
    clearance_m: float = 0.02
    clear_gain: float = 2.0
    # Once the elbow has come within ``stretch_rad`` of straight (the arm near the end of its
    # reach), the servo moves the groove along the wire towards the shoulder at ``reach_gain``
    # (1/s) for the rest of the episode: the wire is as good a grasp there, and nearer
    stretch_rad: float = 0.15
    reach_gain: float = 1.0
    transitions: list[Transition] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.state = GraspState.ALIGN
        self._since = 0.0
        self._retries = 0
        self._R0: np.ndarray | None = None
        self._p0: np.ndarray | None = None
        self._sweep = 1.0
        self._best_depth = np.inf
        self._best_t = 0.0
        self.limit_reached = False
        self.failed_grasp: str | None = None  # why the last close failed (CLOSED_ON_NOTHING...)
        self.saw_wire = False  # a detection (or the truth) reported the wire at least once
        self._align_best: tuple[float, float] | None = None
        self._seen = 0
        self._at_depth_since: float | None = None
        self._retreat: tuple[float, float] | None = None
        self._retreat_blocked = False
        self._servo = np.array([self.arm.q_index[j] for j in SERVO_JOINTS])
        self._q_cmd: np.ndarray | None = None  # the position the joints are commanded to
        self._lag = np.zeros(len(self._servo))  # commanded minus measured (servo joints)
        self._blocked = np.zeros(len(self._servo), dtype=int)  # +1/-1: stopped that way
        self._clamp = self.arm.q_index["clamp"]
        self._f = self.arm.intrinsics.f
        self._depth_sum = 0.0  # the approach's integral of the depth error (m s)
        self._pitch0: float | None = None  # the base's pitch at the start (rad)
        self._unpitch = np.eye(3)  # the base's pitch since the start undone (base frame)
        # each fitting as the wire's direction through it and its stretch along that direction
        self._fittings = []
        for a, b in self.fittings:
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            u = (b - a) / np.linalg.norm(b - a)
            self._fittings.append((u, *sorted((float(u @ a), float(u @ b)))))
        self._stretched = False  # the arm has come near full stretch in this episode

    @property
    def retries(self) -> int:
        return self._retries

    def _go(self, target: GraspState, t: float, reason: str) -> None:
        if target is not self.state:
            self.transitions.append(Transition(t, self.state, target, reason))
            self.state = target
            if target is GraspState.ALIGN:  # a new alignment: nothing carried over
                self._align_best = None
                self._retreat = None
                self._retreat_blocked = False
            if target is GraspState.APPROACH:
                self._at_depth_since = None
                self._depth_sum = 0.0
            self._since = t

    def _grasp_failed(self, t: float, why: str, detail: str) -> None:
        """A close that did not grasp: open and retry while retries are left, else abort
        (``failed_grasp`` keeps why)."""
        self.failed_grasp = why
        if self._retries < self.max_retries:
            self._retries += 1
            self._go(GraspState.RETRY, t, f"{detail}: opening to retry")
        else:
            self._go(GraspState.ABORT, t, f"{detail}; no retries left")

    def _track_commands(self, q: np.ndarray) -> None:
        """Compare where the servo joints are with where they were commanded to be, and mark a
        joint that falls ``blocked_lag_rad`` behind as blocked in that direction (until its lag
        drops below ``blocked_release_rad``)."""
        if self._q_cmd is None:
            self._q_cmd = q.copy()
        lag = self._q_cmd[self._servo] - q[self._servo]
        self._lag = lag
        release = np.abs(lag) < self.blocked_release_rad
        release |= np.sign(lag) != self._blocked  # behind the other way: not that stop
        self._blocked = np.where(release, 0, self._blocked)
        self._blocked = np.where(np.abs(lag) > self.blocked_lag_rad, np.sign(lag).astype(int),
                                 self._blocked)

    def _commanded(self, qdot: np.ndarray) -> np.ndarray:
        """Integrate the velocities sent (as the arm's position servos do: within the velocity
        and position limits) into the commanded position."""
        a = self.arm
        v = np.clip(qdot, -a.velocity_limit, a.velocity_limit)
        self._q_cmd = np.clip(self._q_cmd + v * self.dt, a.lower, a.upper)
        return qdot

    def _solve(self, q: np.ndarray, Js: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint velocities for the task ``Js qdot = v`` within the limits.  A blocked joint
        (``_track_commands``) may not move further into its stop, so the others take over its
        share of the task, and its command is drawn back to ``blocked_hold_rad`` ahead of it
        (no wind-up for it to undo before it can move away from the stop)."""
        a = self.arm
        qs = q[self._servo]
        lower = np.where(self._blocked < 0, np.maximum(a.lower[self._servo], qs),
                         a.lower[self._servo])
        upper = np.where(self._blocked > 0, np.minimum(a.upper[self._servo], qs),
                         a.upper[self._servo])
        vmax = a.velocity_limit[self._servo] * self.speed_fraction
        sol = solve_joint_velocities(Js, v, qs, lower, upper, vmax, self.dt)
        free = self._blocked == 0
        if sol.task_scale < 1.0 and not free.all():
            # the task has as many rows as the arm has servo joints: without the blocked ones it
            # cannot be done in full, and scaling it down would stop the arm.  Do the rows in
            # order (λ, θ, the depth), then as much of the tilt as the free joints have left
            sol_free = solve_joint_velocities(*_prioritised(Js[:, free], v), qs[free],
                                              lower[free], upper[free], vmax[free], self.dt)
            qd = np.zeros(len(qs))
            qd[free] = sol_free.qdot
        else:
            qd = sol.qdot
        unwind = np.where(self._blocked != 0,
                          self._blocked * np.maximum(np.abs(self._lag) - self.blocked_hold_rad,
                                                     0.0), 0.0) / self.dt
        qdot = np.zeros(a.nv)
        vl = a.velocity_limit[self._servo]
        qdot[self._servo] = np.clip(qd - unwind, -vl, vl)
        return qdot

    def _progress(self, t: float, cost: float | None) -> bool:
        """Track ALIGN's progress; True when ``cost`` has not dropped by align_progress_px in
        align_stall_s."""
        best = self._align_best
        if cost is None or best is None or cost < best[0] - self.align_progress_px:
            self._align_best = (np.inf if cost is None else cost, t)
            return False
        return t - self._align_best[1] > self.align_stall_s

    def _start_axis(self, q: np.ndarray) -> np.ndarray:
        """The start direction of the optical axis, in the current camera frame (CV), the base's
        pitch since the start undone (:meth:`_follow_base`)."""
        return self.arm.T_world_camera_cv(q).rotation.T @ (self._unpitch @ self._R0[:, 2])

    def _follow_base(self, pitch_rad: float | None) -> None:
        """The rotation, in the base's frame, that undoes the base's pitch since the first
        call: M^T Ry(pitch0 - pitch) M, M the base's mounting on the chassis (the IMU's pitch
        is about the chassis's y axis).  Only the pitch: a roll about the wire carries the
        camera around the wire's own axis, which leaves the wire parallel to the groove."""
        if pitch_rad is None or self.base_mount is None:
            return
        if self._pitch0 is None:
            self._pitch0 = float(pitch_rad)
        a = self._pitch0 - float(pitch_rad)
        c, s = np.cos(a), np.sin(a)
        Ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        M = np.asarray(self.base_mount, dtype=float)
        self._unpitch = M.T @ Ry @ M

    def _along_wire(self, q: np.ndarray, Js: np.ndarray, v: np.ndarray,
                    f: Features | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The task with rows for the hand's place along the wire, which the servo's rows
        leave free (on its own the hand drifts there as it aligns): one for each fitting the
        hand is nearer than ``clearance_m`` (the gap's rate, driven back to ``clearance_m``),
        or, with none so near and once the arm has come near full stretch, one that brings
        the groove along the wire towards the shoulder (the wire's direction from ``f``'s
        θ)."""
        rows, targets = [], []
        extents = self.arm.hand_extents(q, [u for u, _, _ in self._fittings])
        for (_, f_lo, f_hi), ((lo, hi), (rate_lo, rate_hi)) in zip(self._fittings, extents,
                                                                     strict=True):
            if f_lo + f_hi > lo + hi:  # the fitting on the +u side: the gap ahead of the hand
                gap, rate = f_lo - hi, -rate_hi
            else:
                gap, rate = lo - f_hi, rate_lo
            if gap < self.clearance_m:
                rows.append(rate[self._servo])
                targets.append(self.clear_gain * (self.clearance_m - gap))
        self._stretched |= bool(abs(q[self.arm.q_index["elbow_pitch"]]) < self.stretch_rad)
        if not rows and f is not None and f.found and self._stretched:
            th = np.radians(f.theta_deg)  # the line's image direction (-sin, cos): CV frame
            u = self.arm.T_world_camera_cv(q).rotation @ np.array([-np.sin(th), np.cos(th), 0.0])
            out, rate = self.arm.reach_along(q, u)
            rows.append(rate[self._servo])
            targets.append(-self.reach_gain * out)
        if not rows:
            return Js, v
        # as many rows as joints: the first three (the line and the depth, or the camera's
        # motion) in full, then what the joints have left of the tilt and the gaps, the least
        # of it dropped (in the still world one tilt the arm cannot make at all: that one)
        return _prioritised(np.vstack([Js, rows]), np.concatenate([v, targets]))

    def _search_qdot(self, q: np.ndarray) -> np.ndarray:
        """Back off ``search_backoff_m`` along the start axis, then sweep sideways along the
        start frame's x axis (across the wire's usual direction) at that depth and the start
        orientation, reversing at +-search_span_m."""
        T = self.arm.T_world_camera_cv(q)
        off = T.rotation.T @ (T.translation - self._p0)  # displacement, current camera frame
        side = float((T.translation - self._p0) @ self._R0[:, 0])
        if abs(side) > self.search_span_m:
            self._sweep = -np.sign(side)
        z0 = self._start_axis(q)
        x0 = T.rotation.T @ self._R0[:, 0]
        z_move = T.rotation.T @ self._R0[:, 2]
        # first back off along the start axis (the open clamp lever stands 0.18 m out from the
        # camera, to one side: sweeping sideways near the wire would swing it into the wire),
        # then sweep
        back = float(off @ z_move) + self.search_backoff_m
        sweep = self._sweep * self.search_speed if abs(back) < self.backoff_done_m else 0.0
        lin = sweep * x0 - self.backoff_gain * back * z_move
        Jc = self.arm.camera_jacobian_cv(q)[:, self._servo]
        v = np.concatenate([lin, self.gains[3] * np.array([-z0[1], z0[0]])])
        return self._solve(q, *self._along_wire(q, Jc[:5], v))

    def _servo_qdot(self, q: np.ndarray, f: Features, depth_target: float | None,
                    hold_line: bool = False) -> np.ndarray:
        """Servo (λ, θ) to zero and the depth to ``depth_target`` (None: hold it); with
        ``hold_line`` only the depth moves (λ and θ held where they are)."""
        a = self.arm
        task = WireServoTask(depth_target_m=depth_target if depth_target else f.depth_m,
                             f=self._f)
        e = task.error(f.theta_deg, f.lambda_px, f.depth_m)
        if hold_line:
            e = e * np.array([0.0, 0.0, 1.0])
        elif self.base_mount is not None and self.state is GraspState.APPROACH:
            bound = self.depth_sum_m / self.depth_ki
            self._depth_sum = float(np.clip(self._depth_sum + e[2] * self.dt, -bound, bound))
            e = e + np.array([0.0, 0.0, self.depth_ki * self._depth_sum])
        L = task.jacobian(f.theta_deg, f.lambda_px, f.depth_m)
        Jc = a.camera_jacobian_cv(q)[:, self._servo]
        z_des = self._start_axis(q)
        tilt = np.array([-z_des[1], z_des[0]])
        # λ in normalised image units (λ / f) so that every row is O(1) per metre or radian and
        # the damped least squares weighs them alike.
        scale = np.array([1.0 / task.f, 1.0, 1.0])[:, None]
        Js = np.vstack([scale * (L @ Jc), Jc[3:5]])
        v = -np.asarray(self.gains) * np.concatenate([scale[:, 0] * e, -tilt])
        return self._solve(q, *self._along_wire(q, Js, v, None if hold_line else f))

    def act(self, q: np.ndarray, f: Features, t: float,
            base_pitch_rad: float | None = None) -> np.ndarray:
        """Joint velocities for this frame (the clamp's included), and state updates.

        ``f.depth_m`` nan means the depth is unknown (no rangefinder sees the wire): the servo
        then holds the depth, with ``nominal_depth_m`` in the interaction matrix.  The
        velocities are taken to be applied for ``dt`` (they are integrated into the commanded
        position that tells a blocked joint).  ``base_pitch_rad``: the chassis's pitch (the
        IMU's) when the base can pitch (with ``base_mount``); None: a base that does not.
        """
        q = np.asarray(q, dtype=float)
        self._follow_base(base_pitch_rad)
        self._track_commands(q)
        return self._commanded(self._act(q, f, t))

    def _act(self, q: np.ndarray, f: Features, t: float) -> np.ndarray:
        """What every state does first, then the state's handler (and, when that hands on, the
        new state's, on the same frame)."""
        depth_known = bool(np.isfinite(f.depth_m))
        if not depth_known:
            f = Features(f.found, f.theta_deg, f.lambda_px, self.nominal_depth_m, f.fresh)
        if self._R0 is None:
            T0 = self.arm.T_world_camera_cv(q)
            self._R0, self._p0 = T0.rotation.copy(), T0.translation.copy()
            if not f.found:
                self._go(GraspState.SEARCH, t, "no wire in view at the start")
        servoing = self.state in (GraspState.ALIGN, GraspState.APPROACH)
        if servoing and not f.found:
            self._go(GraspState.SEARCH, t, "wire lost")
            servoing = False
        self._seen = self._seen + 1 if (f.found and f.fresh) else 0
        self.saw_wire |= bool(f.found)
        if servoing and not f.fresh:
            return self._standstill()  # a held estimate: stand still until the next measurement
        while True:
            state = self.state
            qdot = self._HANDLERS[state](self, q, f, t, depth_known)
            if qdot is not _HAND_ON:
                return qdot
            assert self.state is not state, f"{state} handed on without leaving"

    def _standstill(self) -> np.ndarray:
        return np.zeros(self.arm.nv)

    # -- the states' handlers ------------------------------------------------------------------
    # Each takes (q, the frame's features with nominal_depth_m standing in for an unknown depth,
    # t, whether the depth was measured) and returns the joint velocities, or _HAND_ON when it
    # moved to a state whose handler must run on this same frame.

    def _on_search(self, q: np.ndarray, f: Features, t: float, depth_known: bool) -> _Handled:
        """Sweep until the wire has been seen on ``confirm_frames`` fresh frames in a row."""
        if f.found and self._seen >= self.confirm_frames:
            self._go(GraspState.ALIGN, t, f"wire found ({self._seen} frames in a row)")
            return self._standstill()
        if f.found:
            return self._standstill()  # stop and look again before turning to it
        return self._search_qdot(q)

    def _on_align(self, q: np.ndarray, f: Features, t: float, depth_known: bool) -> _Handled:
        """Servo λ and θ to zero, the wire kept ``align_depth_m`` away (backing off first when it
        is nearer); APPROACH once aligned, ABORT when the alignment stalls."""
        if (depth_known and f.depth_m < self.align_depth_m - self.retreat_margin_m
                and abs(f.lambda_px) >= self.align_px and not self._retreat_blocked):
            return self._back_off(q, f, t)
        if self._progress(t, abs(f.lambda_px) + self.align_cost_px_per_deg * abs(f.theta_deg)):
            self.limit_reached = True
            self._go(GraspState.ABORT, t,
                     f"alignment stalled at lambda {f.lambda_px:.1f} px, theta "
                     f"{f.theta_deg:.1f} deg: a joint limit or the arm's reach")
            return self._standstill()
        if abs(f.lambda_px) < self.align_px and abs(f.theta_deg) < self.align_deg:
            self._go(GraspState.APPROACH, t,
                     f"aligned: lambda {f.lambda_px:.1f} px, theta {f.theta_deg:.1f} deg")
            self._best_depth, self._best_t = f.depth_m, t
            return _HAND_ON
        return self._servo_qdot(q, f, max(f.depth_m, self.align_depth_m)
                                if depth_known else None)

    def _back_off(self, q: np.ndarray, f: Features, t: float) -> np.ndarray:
        """ALIGN too near to move sideways: first straight back along the line of sight, unless
        that makes no headway for ``stall_s`` (then align from here: logged, and no more
        backing off in this alignment)."""
        if self._retreat is None or f.depth_m > self._retreat[0] + self.retreat_progress_m:
            self._retreat = (f.depth_m, t)
        elif t - self._retreat[1] > self.stall_s:
            self._retreat_blocked = True
            self.transitions.append(Transition(
                t, self.state, self.state, f"cannot back off at depth {f.depth_m * 1000:.0f} mm: "
                                           "aligning from here"))
        self._progress(t, None)
        return self._servo_qdot(q, f, self.align_depth_m, hold_line=True)

    def _on_approach(self, q: np.ndarray, f: Features, t: float, depth_known: bool) -> _Handled:
        """Servo λ and θ to zero and the depth to ``press_m`` inside the seated depth; CLOSE
        once pressed in and on the line, ALIGN when λ drifts off, ABORT when the depth
        stalls."""
        if not depth_known:
            self._best_t = t
            return self._servo_qdot(q, f, None)  # keep aligning until a beam sees it
        if abs(f.lambda_px) > self.realign_px:
            self._go(GraspState.ALIGN, t, f"drifted: lambda {f.lambda_px:.1f} px")
            return self._servo_qdot(q, f, max(f.depth_m, self.align_depth_m))
        pressed = abs(f.depth_m - self.seated_depth_m) < self.close_depth_m
        if self._seated(f, t, pressed):
            self._go(GraspState.CLOSE, t, f"seated: depth {f.depth_m * 1000:.1f} mm, lambda "
                     f"{f.lambda_px:.1f} px, theta {f.theta_deg:.1f} deg")
            return _HAND_ON
        if pressed:
            self._best_t = t  # at the seat, waiting for the line: not a stall
        elif f.depth_m < self._best_depth - self.stall_m:
            self._best_depth, self._best_t = f.depth_m, t
        elif t - self._best_t > self.stall_s:
            short = f.depth_m - self.seated_depth_m
            if short < self.mouth_m and self._on_line(f, 2.0):
                self._go(GraspState.CLOSE, t, f"approach stalled {short * 1000:.1f} mm short of "
                         "the seat, the wire between the groove's flanges: closing on it")
                return _HAND_ON
            self.limit_reached = True
            self._go(GraspState.ABORT, t,
                     f"approach stalled at depth {f.depth_m * 1000:.1f} mm (seated "
                     f"{self.seated_depth_m * 1000:.1f} mm): a joint limit or the arm's reach")
            return self._standstill()
        return self._servo_qdot(q, f, self.seated_depth_m - self.press_m)

    def _seated(self, f: Features, t: float, pressed: bool) -> bool:
        """Pressed in and on the line within the close tolerances; pressed into the groove for
        ``seat_wait_s``, the groove holds the wire: a detector's noise then allows twice the
        line tolerances."""
        if not pressed:
            self._at_depth_since = None
        elif self._at_depth_since is None:
            self._at_depth_since = t
        k = 2.0 if pressed and t - self._at_depth_since >= self.seat_wait_s else 1.0
        return pressed and self._on_line(f, k)

    def _on_line(self, f: Features, k: float = 1.0) -> bool:
        """λ and θ within ``k`` times the close tolerances."""
        return abs(f.lambda_px) < k * self.close_px and abs(f.theta_deg) < k * self.close_deg

    def _on_close(self, q: np.ndarray, f: Features, t: float, depth_known: bool) -> _Handled:
        """Close the clamp; VERIFY once it is closed on the wire, a failed grasp when it goes
        past the wire's stop or stops short of it for ``close_timeout_s``."""
        qdot = self._squeeze_qdot(q, f, depth_known)
        clamp = q[self._clamp]
        if self._went_past_the_stop(clamp, t):
            return qdot
        if clamp >= self.arm.clamp_closed_rad:
            self._go(GraspState.VERIFY, t, f"clamp closed on the wire ({clamp:.3f} rad)")
        elif t - self._since > self.close_timeout_s:
            self._grasp_failed(t, NOT_SEATED, f"the clamp stopped at {clamp:.3f} rad, short of "
                               "its stop on a seated wire: the wire is not down in the groove")
        return qdot

    def _on_verify(self, q: np.ndarray, f: Features, t: float, depth_known: bool) -> _Handled:
        """Keep squeezing while the env checks the grasp (which ends the episode); a failed
        grasp when the clamp goes past the wire's stop or ``verify_s`` pass unconfirmed."""
        qdot = self._squeeze_qdot(q, f, depth_known)
        if not self._went_past_the_stop(q[self._clamp], t) and t - self._since > self.verify_s:
            self._grasp_failed(t, NOT_SEATED, "grasp not confirmed: the wire is off the "
                               "groove's axis or not touching both jaws")
        return qdot

    def _squeeze_qdot(self, q: np.ndarray, f: Features, depth_known: bool) -> np.ndarray:
        """CLOSE's and VERIFY's command: the clamp closing at full speed (then squeezing) and,
        while the wire is measured, the depth pressed on with λ and θ held."""
        if f.found and f.fresh and depth_known:
            # keep pressing the wire into the groove while the clamp closes: the arm's position
            # servo alone holds the gripper where it stopped, which can leave the wire a
            # millimetre short of the groove's bottom
            qdot = self._servo_qdot(q, f, self.seated_depth_m - self.press_m, hold_line=True)
        else:
            qdot = self._standstill()
        qdot[self._clamp] = self.arm.velocity_limit[self._clamp]  # close, then keep squeezing
        return qdot

    def _went_past_the_stop(self, clamp: float, t: float) -> bool:
        """True (and the grasp failed: closed on nothing) when the clamp is within
        ``clamp_past_rad`` of the joint's end, past where a wire in the jaw stops it."""
        if clamp >= self.arm.upper[self._clamp] - self.clamp_past_rad:
            self._grasp_failed(t, CLOSED_ON_NOTHING, f"the clamp went past the wire's stop to "
                               f"{clamp:.2f} rad: nothing in the jaw")
            return True
        return False

    def _on_retry(self, q: np.ndarray, f: Features, t: float, depth_known: bool) -> _Handled:
        """Open the clamp; ALIGN again once it is open."""
        qdot = self._standstill()
        qdot[self._clamp] = -self.arm.velocity_limit[self._clamp]
        if q[self._clamp] < self.clamp_open_rad:
            self._go(GraspState.ALIGN, t, "clamp open again")
        return qdot

    def _on_abort(self, q: np.ndarray, f: Features, t: float, depth_known: bool) -> _Handled:
        return self._standstill()

    _HANDLERS = {
        GraspState.SEARCH: _on_search,
        GraspState.ALIGN: _on_align,
        GraspState.APPROACH: _on_approach,
        GraspState.CLOSE: _on_close,
        GraspState.VERIFY: _on_verify,
        GraspState.RETRY: _on_retry,
        GraspState.ABORT: _on_abort,
    }
