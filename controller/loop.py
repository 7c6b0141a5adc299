"""The closed loop: env + feature source (oracle or a detector) + grasp controller.

With a detector, its (θ, λ) go through :class:`controller.tracking.LineTracker` (alpha-beta
filter, hold through short dropouts, jump gate) and the depth comes from the central
rangefinder (:class:`DepthFromRange`).

:func:`run_episode` plays one episode and records, per control step, what a user needs to see
why an episode failed: time, state, the features the controller used, the oracle's truth and
the action.  Failures are classified as ``timeout``, ``wire lost``, ``collision``,
``closed on nothing`` or ``limit reached``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .arm import ArmModel
from .grasp import Features, GraspController, GraspState
from .tracking import LineTracker

__all__ = ["EpisodeResult", "run_episode", "features_from_oracle", "DepthFromRange"]

WIRE_RADIUS_M = 0.008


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


def features_from_oracle(info: dict) -> Features:
    return Features(bool(info["has_wire"]), info["theta_deg"], info["lambda_px"],
                    info["depth_m"])


class DepthFromRange:
    """Depth to the wire's axis from the central rangefinder (plus one wire radius) when it
    hits, else the last value (initially a prior)."""

    def __init__(self, prior_m: float = 0.2):
        self.value = prior_m

    def __call__(self, obs: dict) -> float:
        r = float(obs["range"][0])
        if 0.0 < r < 1.0:
            self.value = r + WIRE_RADIUS_M
        return self.value


def run_episode(env, seed: int, detector=None, arm: ArmModel | None = None,
                record: bool = True) -> EpisodeResult:
    """One episode with the oracle's features (``detector`` None) or a detector's."""
    arm = arm or ArmModel()
    t0 = time.perf_counter()
    obs, info = env.reset(seed=seed)
    set_name = str(info.get("set", ""))
    ctl = GraspController(arm, env.seated_depth_m, dt=1.0 / env.metadata["render_fps"])
    depth = DepthFromRange()
    tracker = LineTracker(dt=ctl.dt)  # holds through short dropouts, rejects jumps
    steps = []
    t = 0.0
    term = trunc = False
    while not (term or trunc):
        if detector is None:
            f = features_from_oracle(info)
        else:
            d = detector.detect(obs["image"])
            est = tracker.update(bool(d.found), d.theta_deg, d.lambda_px)
            f = Features(est.valid, est.theta_deg, est.lambda_px, depth(obs))
        qdot = ctl.act(obs["qpos"].astype(float), f, t)
        action = env.action_from_velocity(qdot)
        if record:
            steps.append({"t": round(t, 3), "state": ctl.state.value, "found": f.found,
                          "theta_deg": f.theta_deg, "lambda_px": f.lambda_px,
                          "depth_m": f.depth_m, "true_theta_deg": info["theta_deg"],
                          "true_lambda_px": info["lambda_px"], "true_depth_m": info["depth_m"],
                          "has_wire": info["has_wire"]})
        obs, reward, term, trunc, info = env.step(action)
        t = info["time_s"]
        if ctl.state is GraspState.ABORT:
            break
    if info.get("success"):
        reason = "grasped"
    elif info.get("obstacle_contact"):
        reason = "collision"
    elif ctl.state in (GraspState.VERIFY, GraspState.ABORT, GraspState.RETRY):
        reason = "closed on nothing"
    elif ctl.state is GraspState.SEARCH:
        reason = "wire lost"
    else:
        reason = "timeout"
    final = {k: info.get(k) for k in ("theta_deg", "lambda_px", "depth_m", "seat_mm",
                                      "seat_deg", "groove_contact", "clamp_contact")}
    return EpisodeResult(seed, bool(info.get("success")), reason, float(t),
                         time.perf_counter() - t0, final, list(ctl.transitions), steps,
                         set=set_name)
