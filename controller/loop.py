"""The closed loop: env + feature source (the oracle, a detector, or a perturbed oracle) + grasp
controller.

Feature sources
---------------
- :class:`OracleSource`: the env's ground truth (θ, λ and the distance to the wire's axis),
  straight into the controller.
- :class:`DetectorSource`: a detector's (θ, λ) on every camera frame (the image for the vision
  methods, the gripper's range readings for ``rangefinder``), through
  :class:`controller.tracking.LineTracker` (alpha-beta filter, hold through short dropouts,
  jump gate); the depth comes from the gripper's rangefinders: the nearest hit of the group of
  hits that holds the central beam's, else of all (:class:`DepthFromRange`).
- :class:`PerturbedOracleSource`: the oracle's (θ, λ) with injected error (Gaussian noise,
  a constant bias, dropouts), through the same tracker and depth as a detector. It measures how
  much detection error the grasp tolerates.

:func:`run_episode` plays one episode and records, per control step, what a user needs to see
why an episode failed: time, state, the features the controller used, the raw detection, the
oracle's truth.  Failures are classified (:func:`_classify`) as ``timeout``, ``wire lost``,
``wire not found``, ``collision``, ``closed on nothing``, ``not seated`` or ``limit reached``.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from conventions import NO_WIRE_LAMBDA_PX, NO_WIRE_THETA_DEG, WIRE_RADIUS_M, theta_error_deg

from .arm import ArmModel, rotation_from_quat
from .grasp import CLOSED_ON_NOTHING, NOT_SEATED, Features, GraspController, GraspState
from .tracking import LineTracker, TrackStatus

__all__ = ["EpisodeResult", "run_episode", "LATENCY_STEPS", "OVERLAPS", "check_latency_steps",
           "features_from_oracle",
           "DepthFromRange", "OracleSource", "DetectorSource", "PerturbedOracleSource",
           "REASONS"]

# A detected line steeper than this is taken for clutter: episodes start with the wire within
# 35 degrees of the image's vertical and the servo only turns it towards 0.
MAX_PLAUSIBLE_THETA_DEG = 60.0
# Control periods from a frame to the features of it reaching the controller (camera
# exposure and transfer, detection): a real arm moves on while its detector works.
LATENCY_STEPS = 1


def check_latency_steps(value) -> int:
    """``value`` if it is a valid latency (a whole number of control periods, >= 0)."""
    if not (isinstance(value, int) and value >= 0):
        raise ValueError(f"latency_steps must be an integer >= 0, not {value!r}")
    return value


REASONS = ("grasped", "timeout", "wire lost", "wire not found", "collision", CLOSED_ON_NOTHING,
           NOT_SEATED, "limit reached")


@dataclass
class EpisodeResult:
    seed: int
    success: bool
    reason: str
    time_s: float
    wall_s: float
    final: dict
    transitions: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    set: str = ""
    start: dict = field(default_factory=dict)
    config: dict = field(default_factory=dict)
    retries: int = 0
    stats: dict = field(default_factory=dict)


def features_from_oracle(info: dict) -> Features:
    return Features(bool(info["has_wire"]), info["theta_deg"], info["lambda_px"],
                    info["depth_m"])


class DepthFromRange:
    """Depth to the wire's axis from the gripper's rangefinders (all parallel to the approach
    axis): the nearest hit between 3 cm and 1 m, plus one wire radius; nan when no beam hits
    (the wire is off to the side): the controller then holds its depth.

    The hits a wire gives lie within one radius of each other (each beam meets the cylinder
    between its nearest line and its axis), so hits further apart than that belong to different
    things.  When the central beam (the one named ``central``, on the camera's axis) hits and
    the line the controller follows passes the image centre within the wire's half width (so
    the beam meets the wire, or a thing in front of it), only the group of hits that holds the
    central hit counts: a thing nearer than the wire that only the fan sees (a broken strand
    hanging off the wire, the edge of a clamp) is not taken for it.  Otherwise the nearest of
    all the hits counts: the safe side, as a nearer thing stops the approach short rather than
    into it.

    The rangefinder rather than the wire's apparent width: the range is a direct measurement to
    the wire's surface, good to a millimetre, while the width from a patch classifier's mask is
    good to a patch (12 px, a third of the wire's width at the seated distance)."""

    def __init__(self, names: list[str] | None = None, focal_px: float | None = None,
                 central: str = "range") -> None:
        names = list(names or [])
        self._central = names.index(central) if central in names else None
        self.focal_px = focal_px

    def __call__(self, obs: dict, line: tuple[float, float] | None = None) -> float:
        """``line``: the (θ deg, λ px) the controller follows, or None (no line: the nearest
        of all hits)."""
        r = np.asarray(obs["range"], dtype=float)
        ok = (r > 0.03) & (r < 1.0)
        if not ok.any():
            return float("nan")
        hit = r[ok]
        c = self._central
        if (c is not None and c < len(r) and ok[c] and line is not None
                and self.focal_px is not None):
            # the central beam, on the camera's axis, meets the wire when the wire's image
            # line passes the principal point within the wire's half width there
            theta_deg, lambda_px = line
            off_px = abs(lambda_px) * np.cos(np.radians(theta_deg))
            if off_px <= self.focal_px * WIRE_RADIUS_M / (r[c] + WIRE_RADIUS_M):
                order = np.sort(hit)
                group = np.cumsum(np.r_[0, np.diff(order) > WIRE_RADIUS_M])  # gaps split
                hit = order[group == group[np.searchsorted(order, r[c])]]
        return float(hit.min()) + WIRE_RADIUS_M


class OracleSource:
    """Ground truth, straight to the controller."""

    name = "oracle"

    def reset(self, seed: int, dt: float, env=None, arm: ArmModel | None = None) -> None:
        pass

    def __call__(self, obs: dict, info: dict) -> tuple[Features, dict | None]:
        return features_from_oracle(info), None


class _TrackedSource:
    """A measurement of (found, θ, λ) per frame, through the tracker; depth from the range."""

    name = "tracked"

    def reset(self, seed: int, dt: float, env=None, arm: ArmModel | None = None) -> None:
        """A new episode; ``env``'s rangefinder names and ``arm``'s camera give the depth's
        central beam and focal length (without them, the nearest of all hits)."""
        self.tracker = LineTracker(dt=dt)
        self.depth = DepthFromRange(getattr(env, "range_names", None),
                                    arm.intrinsics.f if arm is not None else None)

    def measure(self, obs: dict, info: dict) -> tuple[bool, float, float]:
        raise NotImplementedError

    def __call__(self, obs: dict, info: dict) -> tuple[Features, dict | None]:
        found, th, la = self.measure(obs, info)
        est = self.tracker.update(bool(found), th, la)
        line = (est.theta_deg, est.lambda_px) if est.valid else None
        f = Features(est.valid, est.theta_deg, est.lambda_px, self.depth(obs, line),
                     fresh=est.status is TrackStatus.TRACKING)
        return f, {"found": bool(found), "theta_deg": float(th), "lambda_px": float(la)}


class DetectorSource(_TrackedSource):
    """A detector on every frame: ``detect(image)`` for vision methods; for the rangefinder
    baseline ``detect(readings)`` with the env's readings reordered to ``beam_names``."""

    def __init__(self, detector, name: str = "ahsl", beam_names: list[str] | None = None,
                 obs_range_names: list[str] | None = None):
        if not callable(getattr(detector, "detect", None)):
            raise TypeError(f"a detector needs a detect(image) method returning a "
                            f"detector.Detection; got {type(detector).__name__}")
        self.detector = detector
        self.name = name
        self._perm = None
        if beam_names is not None:
            where = {n: i for i, n in enumerate(obs_range_names or [])}
            missing = [n for n in beam_names if n not in where]
            if missing:
                raise ValueError(f"the env has no rangefinder {missing[0]!r}")
            self._perm = np.array([where[n] for n in beam_names])

    def measure(self, obs: dict, info: dict) -> tuple[bool, float, float]:
        if self._perm is None:  # a vision method: it disregards the robot's own gripper itself
            d = self.detector.detect(obs["image"])
        else:
            d = self.detector.detect(obs["range"][self._perm].astype(float))
        if d.found and abs(d.theta_deg) > MAX_PLAUSIBLE_THETA_DEG:
            # the arm never meets the wire that steeply
            return False, NO_WIRE_THETA_DEG, NO_WIRE_LAMBDA_PX
        return bool(d.found), float(d.theta_deg), float(d.lambda_px)


class PerturbedOracleSource(_TrackedSource):
    """The oracle's (θ, λ) with Gaussian noise (σ_θ deg, σ_λ px), a constant bias and frames
    dropped with probability ``dropout``; drawn from a Generator seeded by the episode's seed
    (and ``stream``), so the same episode gets the same errors."""

    def __init__(self, sigma_theta_deg: float = 0.0, sigma_lambda_px: float = 0.0,
                 dropout: float = 0.0, bias_theta_deg: float = 0.0,
                 bias_lambda_px: float = 0.0, stream: int = 1):
        self.sigma_theta_deg = float(sigma_theta_deg)
        self.sigma_lambda_px = float(sigma_lambda_px)
        self.dropout = float(dropout)
        self.bias_theta_deg = float(bias_theta_deg)
        self.bias_lambda_px = float(bias_lambda_px)
        self.stream = int(stream)
        self.name = "perturbed oracle"

    def reset(self, seed: int, dt: float, env=None, arm: ArmModel | None = None) -> None:
        super().reset(seed, dt, env, arm)
        self.rng = np.random.default_rng([int(seed), 0x0E7707, self.stream])

    def measure(self, obs: dict, info: dict) -> tuple[bool, float, float]:
        noise = self.rng.normal(size=2)
        drop = self.rng.uniform() < self.dropout
        if not info["has_wire"] or drop:
            return False, NO_WIRE_THETA_DEG, NO_WIRE_LAMBDA_PX
        th = info["theta_deg"] + self.bias_theta_deg + self.sigma_theta_deg * noise[0]
        la = info["lambda_px"] + self.bias_lambda_px + self.sigma_lambda_px * noise[1]
        return True, float(th), float(la)


def _classify(info: dict, ctl: GraspController) -> str:
    """Why the episode ended, from the last step's ``info`` and the controller's state.

    grasped; collision (the arm touched an obstacle); limit reached (ALIGN or APPROACH stalled:
    a joint limit or the arm's reach); closed on nothing / not seated (the last close failed so,
    and no retries were left); and, when the time ran out: wire not found (still searching and
    never saw the wire), wire lost (searching again after losing it), or timeout (in any other
    state).
    """
    if info.get("success"):
        return "grasped"
    if info.get("obstacle_contact"):
        return "collision"
    if ctl.limit_reached:
        return "limit reached"
    if ctl.state is GraspState.ABORT and ctl.failed_grasp:
        return ctl.failed_grasp
    if ctl.state is GraspState.SEARCH:
        return "wire lost" if ctl.saw_wire else "wire not found"
    return "timeout"


#: how a source's work on frame k overlaps the env's step that draws frame k + 1 (with a latency)
OVERLAPS = ("drawing", "thread")


class _Job:
    """One call of the source, run later; :meth:`result` as a ``Future``'s."""

    def __init__(self, runner: _WhileDrawing, fn, args) -> None:
        self._runner, self._fn, self._args = runner, fn, args
        self.done = False
        self._value = self._error = None

    def run(self) -> None:
        if self.done:
            return
        try:
            self._value = self._fn(*self._args)
        except Exception as e:  # raised where the loop asks for the result, as a Future's
            self._error = e
        self.done = True

    def result(self):
        self._runner.run_until(self)
        if self._error is not None:
            raise self._error
        return self._value


class _WhileDrawing:
    """The source's calls, in order, each on this thread during the env's next step while its
    renderer draws (``env.run_while_drawing``): the overlap a worker thread gives, without a
    second thread contending with the env's for Python's lock.  ``submit`` as an executor's."""

    def __init__(self, env) -> None:
        self._env = env
        self._todo: deque[_Job] = deque()

    def submit(self, fn, *args) -> _Job:
        job = _Job(self, fn, args)
        self._todo.append(job)
        return job

    def run_until(self, job: _Job) -> None:
        """Run the calls submitted up to ``job`` that have not run, in order (the tracker's;
        a call handed to a step that did not run it runs here, before the later ones)."""
        while not job.done:
            self._todo.popleft().run()

    def before_step(self) -> None:
        """Hand the oldest call not yet run to the env's coming step (it stays queued until
        it has run)."""
        while self._todo and self._todo[0].done:
            self._todo.popleft()
        self._env.run_while_drawing(self._todo[0].run if self._todo else None)

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        self._env.run_while_drawing(None)
        self._todo.clear()


def _row(t: float, ctl: GraspController, f: Features, info: dict) -> dict:
    """The start of a recorded step: time, state, the features used, the oracle's truth."""
    return {"t": round(t, 3), "state": ctl.state.value, "found": f.found,
            "theta_deg": f.theta_deg, "lambda_px": f.lambda_px, "depth_m": f.depth_m,
            "true_theta_deg": info["theta_deg"], "true_lambda_px": info["lambda_px"],
            "true_depth_m": info["depth_m"], "has_wire": info["has_wire"]}


def _record_and_step(env, ctl, obs, info, f, raw, qdot, t, steps, on_step):
    """Record the control step (into ``steps`` unless None), call ``on_step`` and apply the
    command; returns (obs, info, terminated, truncated, time, the controller aborted)."""
    step = _row(t, ctl, f, info) | {"qpos": obs["qpos"].tolist(), "qvel": obs["qvel"].tolist(),
                                    "qdot_cmd": qdot.tolist()}
    if raw is not None:
        step.update(det_found=raw["found"], det_theta_deg=raw["theta_deg"],
                    det_lambda_px=raw["lambda_px"])
    if steps is not None:
        steps.append(step)
    if on_step is not None:
        on_step(obs, info, step)
    obs, _, term, trunc, info = env.step(env.action_from_velocity(qdot))
    return obs, info, term, trunc, info["time_s"], ctl.state is GraspState.ABORT


class _Delayed:
    """The source's features, ``latency_steps`` control steps after their frame: each call
    hands the source the new frame and returns (features, raw detection, the info of the frame
    they are of).  Until the first frame's features are in, they are waited for (and used for
    steps 0 to L).  With a latency the source runs on frame k while the env plays the next
    step (``before_step``), frames in order; with none, at once on this thread."""

    def __init__(self, source, env, latency_steps: int, overlap: str) -> None:
        self._source = source
        self._latency = latency_steps
        self._drawing = (bool(latency_steps) and overlap == "drawing"
                         and hasattr(env, "run_while_drawing"))
        self._worker = (_WhileDrawing(env) if self._drawing
                        else ThreadPoolExecutor(1) if latency_steps else None)
        self._pending: deque = deque()  # (features being computed, the info of their frame)
        self._used = None

    def __call__(self, obs: dict, info: dict) -> tuple[Features, dict | None, dict]:
        if self._worker is None:
            f, raw = self._source(obs, info)
            return f, raw, info
        self._pending.append((self._worker.submit(self._source, obs, info), info))
        if self._used is None or len(self._pending) > self._latency:
            fut, seen = self._pending.popleft()
            self._used = (*fut.result(), seen)
        return self._used

    def before_step(self) -> None:
        """Just before the env's step: with ``overlap="drawing"``, hand the oldest call not yet
        run to that step, to run while its renderer draws."""
        if self._drawing:
            self._worker.before_step()

    def close(self) -> None:
        if self._worker is not None:
            self._worker.shutdown(wait=True, cancel_futures=True)


class _FeatureStats:
    """Per-episode statistics of the features against the truth of their frame, over the
    steps with the wire in view: how often it was found (the raw detection's, when the source
    has one), and the mean θ and λ errors of the features used."""

    def __init__(self) -> None:
        self.n_wire = self.n_found = 0
        self.err_theta: list[float] = []
        self.err_lambda: list[float] = []

    def add(self, f: Features, raw: dict | None, seen: dict) -> None:
        if seen["has_wire"]:
            self.n_wire += 1
            self.n_found += bool(raw["found"] if raw is not None else f.found)
            if f.found:
                self.err_theta.append(theta_error_deg(f.theta_deg, seen["theta_deg"]))
                self.err_lambda.append(abs(f.lambda_px - seen["lambda_px"]))

    def as_dict(self) -> dict:
        """``found_rate``, ``mean_abs_dtheta_deg``, ``mean_abs_dlambda_px`` (nan: no such
        step)."""
        nan = float("nan")
        return {
            "found_rate": self.n_found / self.n_wire if self.n_wire else nan,
            "mean_abs_dtheta_deg": float(np.mean(self.err_theta)) if self.err_theta else nan,
            "mean_abs_dlambda_px": float(np.mean(self.err_lambda)) if self.err_lambda else nan,
        }


def run_episode(env, seed: int, detector=None, arm: ArmModel | None = None,
                record: bool = True, *, source=None, set_name: str | None = None,
                on_step: Callable[[dict, dict, dict], None] | None = None,
                images: bool = True, latency_steps: int = LATENCY_STEPS,
                overlap: str = "drawing", wind_mps: float | None = None) -> EpisodeResult:
    """Play one episode: the env reset with ``seed``, a feature source, a grasp controller.

    The features are the oracle's (``detector`` and ``source`` None), a detector's through
    the tracker and the rangefinder depth (``detector``), or any feature ``source``'s.  The
    episode ends when the env terminates or truncates it, or when the controller aborts.

    ``latency_steps`` (L): the features of the frame taken at step k reach the controller at
    step k + L, as on a robot whose camera, transfer and detection take L control periods
    (the arm's joint readings stay current).  Until the first frame's features are in, the
    arm waits for them (they are used for steps 0 to L).  With L ≥ 1 the source works on a
    frame while the env plays the next step, frames in order (the same episode every time).

    Parameters
    ----------
    env : GroundWireGraspEnv
        A ``wiregrasp/GroundWireGrasp-v2`` env (unwrapped).  The loop reads only what its
        docstring lists for a controller: observation, info, ``metadata["render_fps"]``,
        ``action_from_velocity``, ``seated_depth_m``, ``range_names``.
    seed : int
        The env's seed for the episode (the start pose, the scene, the wire's set when
        ``set_name`` is None); a seed gives the same episode every time.
    detector : object with ``detect(image)``, optional
        A detector, wrapped in a :class:`DetectorSource` (ignored when ``source`` is given).
    arm : ArmModel, optional
        The arm's model (default: a new ``ArmModel()``).
    record : bool
        Keep every control step's row in ``EpisodeResult.steps`` (False: an empty list).
    source : OracleSource, DetectorSource, PerturbedOracleSource or the like, optional
        The feature source: ``reset(seed, dt, env, arm)`` and ``source(obs, info)`` returning
        (:class:`Features`, the raw detection or None).
    set_name : {"A", "B"}, optional
        Fixes the episode's wire set (None: drawn from the seed).
    on_step : callable, optional
        ``on_step(obs, info, step)`` on every control step before the action is applied (for
        videos), ``step`` being the recorded row; once more after the last step, with a row
        of no features and the episode's ``success``.
    images : bool
        Render the camera image (False: faster, for sources that do not look at it).
    latency_steps : int
        L above, an integer >= 0.  Default ``LATENCY_STEPS`` (1); 0: the world waits for the
        detector.
    overlap : {"drawing", "thread"}
        How the source overlaps the env's next step (with L ≥ 1): ``"drawing"`` on this
        thread while the env's renderer draws the next frame (``env.run_while_drawing``; an
        env without it gets the worker thread), ``"thread"`` on one worker thread for the
        whole step (for a source that waits on another process, such as
        ``controller.vision.DetectorProcess``).
    wind_mps : float, optional
        The mean wind at the robot (m/s) for an env whose robot hangs on the wire
        (``dynamics="hanging"``); None: drawn per episode by the env.

    Returns
    -------
    EpisodeResult
        Success, the reason (one of ``REASONS``, see :func:`_classify`), the time, the final
        seat, the transitions, the retries, the recorded steps (time, state, the features
        used, the raw detection, the oracle's truth, joint positions, velocities and
        commands), the episode's draws and the feature statistics (``found_rate``,
        ``mean_abs_dtheta_deg``, ``mean_abs_dlambda_px``, over the steps with the wire in
        view).

    Raises
    ------
    ValueError
        ``latency_steps`` or ``overlap`` is not valid.
    TypeError
        ``detector`` has no ``detect`` method.

    Examples
    --------
    >>> import gymnasium
    >>> import sim
    >>> from controller.loop import run_episode
    >>> env = gymnasium.make(sim.ENV_ID).unwrapped
    >>> result = run_episode(env, 1000, set_name="A", images=False)
    >>> result.success, result.reason
    (True, 'grasped')
    >>> [tr.target.value for tr in result.transitions]
    ['approach', 'close', 'verify']
    >>> env.close()
    """
    check_latency_steps(latency_steps)
    if overlap not in OVERLAPS:
        raise ValueError(f"overlap must be one of {OVERLAPS}, got {overlap!r}")
    arm = arm or ArmModel()
    if source is None:
        source = OracleSource() if detector is None else DetectorSource(detector)
    t0 = time.perf_counter()
    options = ({"images": bool(images)} | ({"set": set_name} if set_name else {})
               | ({"wind_mps": float(wind_mps)} if wind_mps is not None else {}))
    obs, info = env.reset(seed=seed, options=options)
    start = dict(info.get("start", {})) | dict(info.get("hanging", {}))
    config = dict(info.get("config", {}))
    ep_set = str(info.get("set", ""))
    dt = 1.0 / env.metadata["render_fps"]
    mount = info.get("arm_mount_quat")  # a base that can pitch: the robot hangs on the wire
    fittings = tuple(tuple(f["ends_base_m"]) for f in info.get("fittings", ()))
    ctl = GraspController(arm, env.seated_depth_m, dt=dt,
                          base_mount=None if mount is None else rotation_from_quat(mount),
                          fittings=fittings)
    pitch_at = list(getattr(env, "imu_names", [])).index("pitch_rad") if mount else None
    source.reset(seed, dt, env, arm)
    steps = []
    t = 0.0
    term = trunc = False
    stats = _FeatureStats()
    features = _Delayed(source, env, latency_steps, overlap)
    try:
        while not (term or trunc):
            f, raw, seen = features(obs, info)
            pitch = None if pitch_at is None else float(obs["imu"][pitch_at])
            qdot = ctl.act(obs["qpos"].astype(float), f, t, base_pitch_rad=pitch)
            features.before_step()
            stats.add(f, raw, seen)
            obs, info, term, trunc, t, stop = _record_and_step(
                env, ctl, obs, info, f, raw, qdot, t, steps if record else None, on_step)
            if stop:
                break
    finally:
        features.close()
    if on_step is not None:
        on_step(obs, info, _row(t, ctl, Features(False), info)
                | {"success": bool(info.get("success"))})
    final = {k: info.get(k) for k in ("theta_deg", "lambda_px", "depth_m", "seat_mm",
                                      "seat_deg", "groove_contact", "clamp_contact")}
    return EpisodeResult(seed, bool(info.get("success")), _classify(info, ctl), float(t),
                         time.perf_counter() - t0, final, list(ctl.transitions), steps,
                         set=ep_set, start=start, config=config, retries=ctl.retries,
                         stats=stats.as_dict())
