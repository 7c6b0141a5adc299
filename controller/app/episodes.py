"""Many closed-loop episodes: the same seeds for every feature source, in one process or many.

Episode ``i`` of a run with seed ``S`` plays env seed ``S + i`` under set A's conditions when
``i`` is even and set B's when it is odd, whatever the feature source and the number of
workers: every method meets the same randomised episodes, and a run with 2 workers gives the
same rows as one with 1 (the rows are returned in episode order; only wall times differ).

Each worker process makes its own env (and so its own renderer) when its first episode comes,
and keeps it for the next ones.
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

import sim
from conventions import atomic_write_bytes
from detector import DEFAULT_METHOD, resolve
from sim.distributed import process_pool, ray_map

from ..arm import ArmModel
from ..loop import (
    LATENCY_STEPS,
    REASONS,
    DetectorSource,
    OracleSource,
    PerturbedOracleSource,
    check_latency_steps,
    run_episode,
)
from ..vision import DetectorProcess
from .errors import UsageError
from .journal import Journal, run_fingerprint, task_key
from .methods import make_loop_detector
from .threads import one_thread_per_process
from .video import record_episode
from .windplot import WIND_BUCKETS_MPS, plot_by_wind

__all__ = ["SourceSpec", "EpisodeTask", "episode_tasks", "EpisodeRunner", "run_tasks",
           "summarise", "write_csv", "validate_spec", "summary_table", "run_grasp"]

SETS = ("A", "B")


@dataclass(frozen=True)
class SourceSpec:
    """Where an episode's features come from.

    ``features``: ``oracle`` (ground truth, straight), ``detector`` (``method``, with ``model``
    for trained methods; None: the bundled model) or ``perturbed`` (the oracle's θ/λ with the
    given error, through the same tracker and range depth as a detector).
    ``latency_steps``: control periods before a frame's features reach the controller
    (``controller.loop.run_episode``).  ``vision_process``: a vision method's detector runs in
    a process of its own (``controller.vision.DetectorProcess``): the same features, frame
    for frame, computed beside the env instead of taking turns with it for Python's lock.
    """

    features: str = "oracle"
    method: str = DEFAULT_METHOD
    model: str | None = None
    sigma_theta_deg: float = 0.0
    sigma_lambda_px: float = 0.0
    dropout: float = 0.0
    bias_theta_deg: float = 0.0
    bias_lambda_px: float = 0.0
    latency_steps: int = LATENCY_STEPS
    vision_process: bool = False

    def __post_init__(self):
        if self.features not in ("oracle", "detector", "perturbed"):
            raise ValueError(f"features must be oracle, detector or perturbed, not "
                             f"{self.features!r}")
        check_latency_steps(self.latency_steps)
        if self.vision_process and not self.looks:
            raise ValueError("a process of its own is for a vision method's detector (one "
                             "that reads the camera image), not for "
                             f"{self.label if self.features != 'detector' else self.method}")

    @property
    def overlap(self) -> str:
        """How the source overlaps the env's step (``controller.loop.run_episode``): a
        detector in a process of its own is waited for on a worker thread through the whole
        step; every other source runs on the loop's thread while the renderer draws."""
        return "thread" if self.vision_process else "drawing"

    @property
    def looks(self) -> bool:
        """Whether the source reads the camera image (the oracle and the rangefinders do not:
        their episodes are played without rendering it, see ``GroundWireGraspEnv``)."""
        return self.features == "detector" and resolve(self.method).reads == "image"

    @property
    def label(self) -> str:
        if self.features == "oracle":
            return "oracle"
        if self.features == "detector":
            return self.method
        parts = []
        if self.sigma_theta_deg or self.sigma_lambda_px:
            parts.append(f"noise {self.sigma_theta_deg:g} deg / {self.sigma_lambda_px:g} px")
        if self.dropout:
            parts.append(f"dropout {self.dropout:g}")
        if self.bias_theta_deg or self.bias_lambda_px:
            parts.append(f"bias {self.bias_theta_deg:g} deg / {self.bias_lambda_px:g} px")
        return "oracle, " + ", ".join(parts) if parts else "oracle, tracked"


@dataclass(frozen=True)
class EpisodeTask:
    index: int
    seed: int
    set: str
    spec: SourceSpec
    keep_steps: bool = False
    #: the env's dynamics ("fixed": the arm's base welded to the world; "hanging": the robot
    #: hangs on the wire in the wind, ``sim.hanging``) and, hanging, the mean wind (m/s;
    #: None: drawn per episode)
    dynamics: str = "fixed"
    wind_mps: float | None = None


def episode_tasks(n: int, seed: int, spec: SourceSpec, *, sets: tuple[str, ...] = SETS,
                  keep_steps: bool = False, dynamics: str = "fixed",
                  wind_mps: float | None = None) -> list[EpisodeTask]:
    """Episodes 0..n-1: env seed ``seed + i``, set ``sets[i % len(sets)]``."""
    return [EpisodeTask(i, seed + i, sets[i % len(sets)], spec, keep_steps, dynamics, wind_mps)
            for i in range(n)]


def validate_spec(spec: SourceSpec) -> None:
    """Load what the spec needs (a model file) in this process, so that a bad model is one
    clear error before any worker starts."""
    if spec.features == "detector":
        _make_detector(spec)


def _make_detector(spec: SourceSpec):
    return make_loop_detector(spec.method, spec.model)


class EpisodeRunner:
    """One env (one renderer), the arm model and the detectors, reused across episodes."""

    def __init__(self, dynamics: str = "fixed"):
        self.env = gym.make(sim.ENV_ID, dynamics=dynamics).unwrapped
        self.arm = ArmModel()
        self._detectors: dict = {}

    def env_for(self, dynamics: str):
        """The env of ``dynamics``: the one there is, or a new one in its place (one
        renderer per process)."""
        if self.env.dynamics != dynamics:
            self.env.close()
            self.env = gym.make(sim.ENV_ID, dynamics=dynamics).unwrapped
        return self.env

    def source(self, spec: SourceSpec):
        if spec.features == "oracle":
            return OracleSource()
        if spec.features == "perturbed":
            return PerturbedOracleSource(spec.sigma_theta_deg, spec.sigma_lambda_px,
                                         spec.dropout, spec.bias_theta_deg, spec.bias_lambda_px)
        key = (spec.method, spec.model, spec.vision_process)
        if key not in self._detectors:
            det = _make_detector(spec)
            if spec.vision_process:
                det = DetectorProcess(det, initializer=one_thread_per_process)
            self._detectors[key] = det
        det = self._detectors[key]
        if resolve(spec.method).reads == "range":
            return DetectorSource(det, spec.method, beam_names=list(det.geometry.names),
                                  obs_range_names=self.env.range_names)
        return DetectorSource(det, spec.method)

    def run(self, task: EpisodeTask, on_step=None, images: bool | None = None
            ) -> tuple[dict, list]:
        """Play ``task``; the camera image is rendered when the source looks at it, when
        ``on_step`` is given (videos) or when ``images`` says so."""
        if images is None:
            images = task.spec.looks or on_step is not None
        env = self.env_for(task.dynamics)
        res = run_episode(env, task.seed, arm=self.arm, source=self.source(task.spec),
                          set_name=task.set, record=task.keep_steps, on_step=on_step,
                          images=images, latency_steps=task.spec.latency_steps,
                          overlap=task.spec.overlap, wind_mps=task.wind_mps)
        return episode_row(task, res), res.steps

    def close(self) -> None:
        for det in self._detectors.values():
            if isinstance(det, DetectorProcess):
                det.close()
        self._detectors.clear()
        self.env.close()


def _fmt(x, nd=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return round(float(x), nd)


def episode_row(task: EpisodeTask, res) -> dict:
    """The CSV row of one episode: who, what was drawn, what happened, how well."""
    f = res.final
    spec = task.spec
    row = {
        "episode": task.index, "seed": task.seed, "set": res.set, "features": spec.features,
        "method": spec.method if spec.features == "detector" else "", "source": spec.label,
        "dynamics": task.dynamics, "success": int(res.success), "reason": res.reason,
        "time_to_grasp_s": _fmt(res.time_s, 2) if res.success else "",
        "sim_time_s": _fmt(res.time_s, 2), "wall_s": _fmt(res.wall_s, 2),
        "realtime_factor": _fmt(res.time_s / res.wall_s if res.wall_s > 0 else float("nan"), 3),
        "retries": res.retries,
        "found_rate": _fmt(res.stats.get("found_rate")),
        "mean_abs_dtheta_deg": _fmt(res.stats.get("mean_abs_dtheta_deg")),
        "mean_abs_dlambda_px": _fmt(res.stats.get("mean_abs_dlambda_px")),
        "final_theta_deg": _fmt(f.get("theta_deg")), "final_lambda_px": _fmt(f.get("lambda_px")),
        "final_depth_mm": _fmt(1000 * f["depth_m"] if f.get("depth_m") is not None else None, 1),
        "seat_mm": _fmt(f.get("seat_mm"), 2), "seat_deg": _fmt(f.get("seat_deg"), 2),
        "last_transition": res.transitions[-1].reason if res.transitions else "",
        "transitions": " | ".join(f"{t.time_s:.2f}s {t.target.value}: {t.reason}"
                                  for t in res.transitions),
    }
    for k, v in {**res.start, **res.config}.items():
        if k not in row:  # booleans as 1 / 0, like "success" and the data sets' columns
            row[k] = int(v) if isinstance(v, bool) else _fmt(v, 4) if isinstance(v, float) else v
    return row


_RUNNER: EpisodeRunner | None = None


def _worker_run(task: EpisodeTask) -> tuple[dict, list]:
    global _RUNNER
    if _RUNNER is None:
        _RUNNER = EpisodeRunner(task.dynamics)
    return _RUNNER.run(task)


def run_tasks(tasks: list[EpisodeTask], *, workers: int = 1, progress: bool = True,
              desc: str = "grasp", runner: EpisodeRunner | None = None,
              ray_address: str | None = None, journal: Journal | None = None,
              video: str | None = None) -> list[tuple[dict, list]]:
    """Play every task; (row, steps) in task order.  ``workers`` > 1 spreads them over
    processes, ``ray_address`` over a Ray cluster's workers.  With a ``journal`` (tasks that
    keep no steps), the tasks it holds are not played again (their rows come back with no
    steps) and every task played is added to it as it finishes.  With ``video`` (a path), the
    first task is played first, in this process, and its video written there (it is never
    taken from the journal, nor added to it)."""
    for spec in {t.spec for t in tasks}:
        validate_spec(spec)
    first, tasks = (tasks[0], tasks[1:]) if video and tasks else (None, tasks)
    keys = [task_key(t) for t in tasks] if journal is not None else []
    kept = {k: journal.done[k] for k in keys if k in journal.done} if journal else {}
    if kept and progress:
        print(f"{desc}: {len(kept)} of {len(tasks)} episodes were played by an interrupted run "
              f"({journal.path}); playing the other {len(tasks) - len(kept)}", file=sys.stderr)
    todo = [t for t, k in zip(tasks, keys, strict=True) if k not in kept] if kept else tasks
    todo_keys = [k for k in keys if k not in kept]
    bar = tqdm(total=len(todo) + (first is not None), desc=desc, unit="episode",
               disable=not progress)
    out: list[tuple[dict, list]] = []
    grasped = [0, 0]  # successes, episodes played, for the bar

    def count(item):
        grasped[0] += item[0]["success"]
        grasped[1] += 1
        bar.set_postfix_str(f"grasped {grasped[0]}/{grasped[1]}")
        bar.update(1)

    def note(item):
        if journal is not None:
            journal.add(todo_keys[len(out)], item[0])
        out.append(item)
        count(item)

    filmed = []
    own = runner is None and (first is not None or (todo and ray_address is None
                                                    and (workers <= 1 or len(todo) <= 1)))
    dynamics = next((t.dynamics for t in ([first] if first else []) + todo), "fixed")
    runner = EpisodeRunner(dynamics) if own else runner
    try:
        if first is not None:
            filmed.append(record_episode(runner, first, video))
            count(filmed[0])
        if not todo:
            pass
        elif ray_address is not None:
            for item in ray_map(_worker_run, todo, ray_address):
                note(item)
        elif workers <= 1 or len(todo) <= 1:
            for task in todo:
                note(runner.run(task))
        else:
            with process_pool(min(workers, len(todo)), one_thread_per_process) as pool:
                for item in pool.imap(_worker_run, todo, chunksize=1):
                    note(item)
    finally:
        bar.close()
        if own:
            runner.close()
        if journal is not None:
            journal.close()
    if kept:
        played = iter(out)
        out = [(kept[k], []) if k in kept else next(played) for k in keys]
    return filmed + out


def summarise(rows: list[dict]) -> dict:
    """The figures of a run: success rate, time to grasp, failure reasons, real-time factor."""
    n = len(rows)
    ok = [r for r in rows if r["success"]]
    times = [float(r["time_to_grasp_s"]) for r in ok]
    rtf = [float(r["realtime_factor"]) for r in rows if r["realtime_factor"] != ""]
    reasons = {k: sum(r["reason"] == k for r in rows) for k in REASONS}
    by_set = {}
    for s in sorted({r["set"] for r in rows}):
        sr = [r for r in rows if r["set"] == s]
        by_set[s] = {"episodes": len(sr), "successes": sum(r["success"] for r in sr),
                     "success_rate": sum(r["success"] for r in sr) / len(sr)}
    found = [float(r["found_rate"]) for r in rows if r["found_rate"] != ""]
    wind = _by_wind(rows)
    return {
        "episodes": n, "successes": len(ok), "success_rate": len(ok) / n if n else float("nan"),
        "median_time_to_grasp_s": statistics.median(times) if times else float("nan"),
        "failures": {k: v for k, v in reasons.items() if k != "grasped" and v},
        "by_set": by_set,
        "realtime_factor_median": statistics.median(rtf) if rtf else float("nan"),
        "realtime_factor_min": min(rtf) if rtf else float("nan"),
        "found_rate_mean": sum(found) / len(found) if found else float("nan"),
        "failed_seeds": [r["seed"] for r in rows if not r["success"]],
        **wind,
    }


def _group(rows: list[dict]) -> dict:
    times = [float(r["time_to_grasp_s"]) for r in rows if r["success"]]
    n = len(rows)
    return {"episodes": n, "successes": sum(r["success"] for r in rows),
            "success_rate": sum(r["success"] for r in rows) / n if n else float("nan"),
            "median_time_to_grasp_s": statistics.median(times) if times else float("nan")}


def _hanging(row: dict) -> bool:
    """Was the episode of ``row`` the hanging robot's?  A row without its ``dynamics`` (an
    earlier version's) was when it records a wind."""
    dynamics = row.get("dynamics", "")
    return dynamics == "hanging" if dynamics else row.get("wind_mps", "") != ""


def _by_wind(rows: list[dict]) -> dict:
    """A hanging robot's episodes by mean wind (2 m/s buckets) and by whether the wire
    vibrated at the grasp point; nothing for the fixed world's rows (calm: their
    ``wind_mps`` is 0)."""
    if not rows or not all(_hanging(r) for r in rows):
        return {}
    edges = WIND_BUCKETS_MPS
    by_wind = {}
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sr = [r for r in rows if lo <= float(r["wind_mps"]) < hi]
        if sr:
            label = f"{lo:g}-{hi:g} m/s" if math.isfinite(hi) else f">={lo:g} m/s"
            by_wind[label] = {"from_mps": lo, **_group(sr)}
    vib = [r for r in rows if float(r.get("vibration_amplitude_mm") or 0) > 0]
    still = [r for r in rows if float(r.get("vibration_amplitude_mm") or 0) == 0]
    by_vib = {k: _group(v) for k, v in (("still wire", still), ("vibrating wire", vib)) if v}
    return {"by_wind": by_wind, "by_vibration": by_vib}


def summary_table(label: str, s: dict) -> str:
    """A run's summary as a small table: its source (the column as wide as its name), the
    episodes, successes, rate, median time to grasp and real-time factor, then by set and the
    failures."""
    fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items()) or "none"
    sets = ", ".join(f"{k} {v['successes']}/{v['episodes']}" for k, v in s["by_set"].items())
    med = s["median_time_to_grasp_s"]
    w = max(10, len(label))
    lines = [
        f"{'source':<{w}} {'episodes':>8} {'grasped':>8} {'rate':>6} {'median t':>9} {'RTF':>5}",
        f"{label:<{w}} {s['episodes']:>8} {s['successes']:>8} {s['success_rate']:>6.3f} "
        f"{(f'{med:.2f} s' if math.isfinite(med) else '-'):>9} "
        f"{s['realtime_factor_median']:>5.2f}",
        f"by set: {sets}; failures: {fails}",
    ]
    for key, what in (("by_wind", "by mean wind"), ("by_vibration", "by the wire's motion")):
        if s.get(key):
            lines.append(f"{what}: " + ", ".join(
                f"{k} {v['successes']}/{v['episodes']}"
                + (f" ({v['median_time_to_grasp_s']:.1f} s)"
                   if math.isfinite(v["median_time_to_grasp_s"]) else "")
                for k, v in s[key].items()))
    return "\n".join(lines)


def write_csv(rows: list[dict], path: str | Path) -> Path:
    """All rows (the union of their columns, in first-seen order), written atomically."""
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue().encode())
    return path


def spec_dict(spec: SourceSpec) -> dict:
    return {**asdict(spec), "label": spec.label}



def run_grasp(spec: SourceSpec, episodes: int, seed: int, out: Path, *, workers: int = 1,
              sets: tuple[str, ...] = SETS, video: str | None = None, keep_steps: bool = False,
              progress: bool = True, ray_address: str | None = None, dynamics: str = "fixed",
              wind_mps: float | None = None) -> tuple[list[dict], list[list], dict]:
    """Episodes of one feature source: rows, step traces and the summary; writes
    ``episodes.csv`` and ``summary.json`` to ``out`` and, with ``video``, the first episode's
    video (played in this process).  Without ``keep_steps``, the episodes played are kept in
    ``out/episodes.partial.jsonl`` as they finish (:mod:`controller.app.journal`): a run
    stopped half-way resumes there, and the journal goes once the outputs are written."""
    if spec.vision_process and (ray_address is not None or (workers > 1 and episodes > 1)):
        raise UsageError("the detector's own process is for one episode runner (--workers 1, "
                         "no --ray): worker processes already share the cores, and a worker "
                         "cannot start a process of its own")
    validate_spec(spec)
    tasks = episode_tasks(episodes, seed, spec, sets=sets, keep_steps=keep_steps,
                          dynamics=dynamics, wind_mps=wind_mps)
    out = Path(out)
    journal = None if keep_steps else Journal(out / "episodes.partial.jsonl",
                                              run_fingerprint([spec]))
    done = run_tasks(tasks, workers=workers, progress=progress, desc=f"grasp ({spec.label})",
                     ray_address=ray_address, journal=journal, video=video)
    rows = [r for r, _ in done]
    summary = {**summarise(rows), "source": spec_dict(spec), "seed": seed,
               "sets": list(sets), "workers": workers, "dynamics": dynamics,
               "wind_mps": wind_mps}
    write_csv(rows, out / "episodes.csv")
    if summary.get("by_wind"):
        plot_by_wind({spec.label: summary}, out / "by_wind.png")
    atomic_write_bytes(out / "summary.json",
                       (json.dumps(summary, indent=2, default=float) + "\n").encode())
    if journal is not None:
        journal.remove()
    return rows, [s for _, s in done], summary
