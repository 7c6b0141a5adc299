"""``wiregrasp swing``: the hanging robot's swing measured in the sim, against the pendulum.

For each of ``seeds`` episodes of ``GroundWireGraspEnv(dynamics="hanging")`` (no images):

- **let go, calm**: the off-line arm has just let go of the wire (the episode's start: the
  chassis level, the arm's weight off centre); the arm stands still for the episode's 20 s.
  The swing's amplitude (half its first peak to peak) and period (from the crossings of its
  mean) against the pendulum estimate of the robot as it stands (``info["hanging"]``: its
  inertia about the wire from MuJoCo's mass matrix, the gravity stiffness m g h);
- **the arm moves, calm**: the base turns at half its speed limit for 1 s, then stands: the
  swing after the stop (half peak to peak; the let-go's and the turn's reaction together);
- **steady wind across the wire** at each of ``winds`` (m/s, direction 90 degrees), the arm
  still: the mean lean and the largest swing of the robot's centre of mass from where it hangs
  in calm air (cm, its roll times its depth under the wire), against the 2.5 to 4.7 cm that
  Qin et al. (Mechanical Sciences 13, 257, 2022) measured on a walking line robot in a 90
  degree crosswind.

Writes ``swing.json`` and ``swing.png`` (roll against time) to ``out``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from matplotlib.figure import Figure
from tqdm import tqdm

import sim
from conventions import atomic_write_bytes
from sim.env import EPISODE_S

__all__ = ["run_swing", "format_swing", "swing_figures"]

ANCHOR_CM = (2.5, 4.7)
DEFAULT_WINDS = (2.0, 4.0, 6.0, 8.0, 10.7)
MOVE_S = 1.0


def _roll_trace(env, seed: int, wind: float, heading: float | None, move: bool
                ) -> tuple[np.ndarray, dict]:
    options = {"images": False, "wind_mps": wind}
    if heading is not None:
        options["wind_direction_deg"] = heading
    _, info = env.reset(seed=seed, options=options)
    hz = env.metadata["render_fps"]
    n = int(round(EPISODE_S * hz))
    roll = []
    for k in range(n):
        a = np.zeros(env.action_space.shape, np.float32)
        if move and k < MOVE_S * hz:
            a[0] = 0.5  # the base's yaw, at half its speed limit
        _, _, term, trunc, step = env.step(a)
        roll.append(step["chassis_roll_deg"])
        if term or trunc:
            break
    return np.array(roll), info["hanging"]


def _period_s(x: np.ndarray, dt: float) -> float:
    """The period from the crossings of the trace's mean (its last half's), NaN with fewer
    than three."""
    y = x - x[len(x) // 2:].mean()
    idx = np.flatnonzero(np.diff(np.sign(y)) != 0)
    return float(2 * np.diff(idx).mean() * dt) if len(idx) >= 3 else float("nan")


def _half_swing(x: np.ndarray, period_s: float, dt: float) -> float:
    """Half the trace's peak to peak over its first two periods (deg)."""
    return float(np.ptp(x[: int(2 * period_s / dt) + 1]) / 2)


def swing_figures(seeds: int = 5, seed: int = 0, winds: tuple[float, ...] = DEFAULT_WINDS,
                  progress: bool = True) -> dict:
    """The figures (see the module docstring) and the traces of the first seed."""
    env = gym.make(sim.ENV_ID, dynamics="hanging").unwrapped
    dt = 1.0 / env.metadata["render_fps"]
    rows, traces = [], {}
    try:
        bar = tqdm(total=seeds * (2 + len(winds)), desc="swing", unit="episode",
                   disable=not progress)
        for s in range(seed, seed + seeds):
            calm, h = _roll_trace(env, s, 0.0, None, move=False)
            bar.update()
            moved, _ = _roll_trace(env, s, 0.0, None, move=True)
            bar.update()
            below = h["com_below_wire_m"]
            rest = float(calm[len(calm) // 2:].mean())
            after = moved[int(MOVE_S / dt) + 1:]
            row = {"seed": s, "period_estimate_s": h["roll_period_estimate_s"],
                   "period_s": _period_s(calm, dt),
                   "letgo_amplitude_deg": _half_swing(calm, h["roll_period_estimate_s"], dt),
                   "move_amplitude_deg": _half_swing(after, h["roll_period_estimate_s"], dt),
                   "com_below_wire_m": below, "rest_roll_deg": rest, "wind": {}}
            if s == seed:
                traces["let go, calm"] = calm.tolist()
                traces["arm moved for 1 s, calm"] = moved.tolist()
            for v in winds:
                w, _ = _roll_trace(env, s, v, 90.0, move=False)
                bar.update()
                dev = np.radians(w - rest)
                row["wind"][f"{v:g}"] = {
                    "mean_lean_deg": float(np.degrees(dev[len(dev) // 2:].mean())),
                    "com_swing_max_cm": float(100 * below * np.abs(dev).max()),
                    "roll_std_deg": float(np.degrees(dev[len(dev) // 2:].std()))}
                if s == seed:
                    traces[f"wind {v:g} m/s across"] = w.tolist()
            rows.append(row)
        bar.close()
    finally:
        env.close()
    return {"seeds": seeds, "seed": seed, "winds_mps": list(winds), "dt_s": dt,
            "anchor_com_swing_cm": list(ANCHOR_CM), "episodes": rows, "traces": traces,
            "summary": _summary(rows, winds)}


def _median(xs) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return float(np.median(xs)) if xs else float("nan")


def _summary(rows: list[dict], winds) -> dict:
    return {
        "period_s": _median(r["period_s"] for r in rows),
        "period_estimate_s": _median(r["period_estimate_s"] for r in rows),
        "letgo_amplitude_deg": _median(r["letgo_amplitude_deg"] for r in rows),
        "move_amplitude_deg": _median(r["move_amplitude_deg"] for r in rows),
        "com_below_wire_m": _median(r["com_below_wire_m"] for r in rows),
        "wind": {f"{v:g}": {k: _median(r["wind"][f"{v:g}"][k] for r in rows)
                            for k in ("mean_lean_deg", "com_swing_max_cm", "roll_std_deg")}
                 for v in winds},
    }


def format_swing(res: dict) -> str:
    s = res["summary"]
    lines = [
        f"the hanging robot's swing, median of {res['seeds']} episodes (seeds {res['seed']} to "
        f"{res['seed'] + res['seeds'] - 1}); its centre of mass {100 * s['com_below_wire_m']:.1f}"
        " cm under the wire",
        f"period: {s['period_s']:.2f} s measured, {s['period_estimate_s']:.2f} s the pendulum "
        "estimate",
        f"let go, calm: amplitude {s['letgo_amplitude_deg']:.2f} deg; the arm turning for "
        f"{MOVE_S:g} s: {s['move_amplitude_deg']:.2f} deg after it stops",
        f"{'wind across (m/s)':>18} {'mean lean (deg)':>16} {'roll sd (deg)':>14} "
        f"{'COM swing max (cm)':>19}",
    ]
    for v, w in s["wind"].items():
        lines.append(f"{v:>18} {w['mean_lean_deg']:>16.2f} {w['roll_std_deg']:>14.3f} "
                     f"{w['com_swing_max_cm']:>19.2f}")
    lines.append(f"anchor: {ANCHOR_CM[0]} to {ANCHOR_CM[1]} cm (a walking line robot in a 90 "
                 "degree crosswind, Qin et al. 2022)")
    return "\n".join(lines)


def _plot(res: dict, path: Path) -> None:
    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
    for name, tr in res["traces"].items():
        t = np.arange(1, len(tr) + 1) * res["dt_s"]
        ax.plot(t, tr, label=name, lw=1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("chassis roll about the wire (deg)")
    ax.set_title(f"the hanging robot's swing (seed {res['seed']})")
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def run_swing(out: str | Path, seeds: int = 5, seed: int = 0,
              winds: tuple[float, ...] = DEFAULT_WINDS, progress: bool = True) -> dict:
    """Measure (:func:`swing_figures`) and write ``swing.json`` and ``swing.png`` to ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = swing_figures(seeds, seed, winds, progress)
    atomic_write_bytes(out / "swing.json", (json.dumps(res, indent=1) + "\n").encode())
    _plot(res, out / "swing.png")
    return res
