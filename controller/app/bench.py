"""``wiregrasp bench``: speed figures, each beside the peer it is measured against in one run.

- sim: the bare render loop of the scene (apply a frame's config, render the camera's colour
  image, sky and sensor model: what any camera frame costs) against ``generate`` with 1 and with 2
  workers on the same frames (which adds the segmentation pass, labels, masks and PNG files).
- detector: the AHSL pipeline against the straightforward reference (scikit-image LBP on each
  patch and scikit-learn's ``SVC.predict``) and OpenCV's Canny + HoughLines on the same frames,
  with the bundled ahsl-plus and wire-net beside them.
- loop: the closed loop's real-time factor (simulated seconds per wall second, 20 Hz camera, one
  process) with ahsl-plus, wire-net and the paper's AHSL in the loop against the same episodes
  with the oracle's features, played without the camera image (the env and controller alone)
  and with it rendered (each source's figure is also given as a multiple of that one, where the
  host's speed cancels out); and for each, the median cost of a control step's stages
  (:data:`STAGES`), so that a change to any of them shows before and after.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import detector
from conventions import IMAGE_HEIGHT, IMAGE_WIDTH
from sim.config import frame_rng
from sim.frames import FrameMaker
from sim.generate import generate

from ..loop import run_episode
from .bench_detector import run_bench
from .episodes import EpisodeRunner, SourceSpec, episode_row, episode_tasks

__all__ = ["run", "bench_sim", "bench_detector", "bench_loop", "render_frames", "STAGES"]

#: the stages of a control step the loop bench times (median ms per step), and what each is
STAGES = {
    "physics": "25 physics steps at 500 Hz and the grasp checks at each",
    "colour": "the colour pass (scene update, culling, shadows, read-back)",
    "ids": "the segmentation (geom id) pass",
    "sky": "the sky and glare of the camera's pose (computed while the renderer draws)",
    "sensor": "sky composite and sensor model on the render",
    "labels": "the oracle's labels (wire line, visible wire pixels) and the observation",
    "detector": "the feature source on the frame (a detector, or the oracle's truth; with a "
                "latency, inside the next env step while the renderer draws; with the vision "
                "process, on a worker thread that waits for the detector's process)",
    "controller": "the grasp controller and the loop's bookkeeping (with a latency, also any "
                  "wait for the features)",
    "env_step": "the whole env step (physics to labels; with a latency, the detector on the "
                "previous frame too, but for the vision process)",
}
_ENV_STAGES = {"physics": "physics_s", "colour": "colour_s", "ids": "ids_s", "sky": "sky_s",
               "sensor": "sensor_s", "labels": "labels_s"}


class _StageClock:
    """The env as the loop sees it (every attribute passed through), recording each step's
    stage seconds (the env's ``last_timings``), its wall time and the time the loop spent
    between two steps."""

    def __init__(self, env):
        self._env = env
        self.rows: list[dict] = []
        self._last_end: float | None = None

    def __getattr__(self, name):
        return getattr(self._env, name)

    def reset(self, **kwargs):
        out = self._env.reset(**kwargs)
        self._last_end = time.perf_counter()
        return out

    def step(self, action):
        t0 = time.perf_counter()
        out = self._env.step(action)
        t1 = time.perf_counter()
        stages = self._env.last_timings
        row = {k: stages.get(v, 0.0) for k, v in _ENV_STAGES.items()}
        row["env_step"] = t1 - t0
        row["between"] = t0 - self._last_end
        self.rows.append(row)
        self._last_end = t1
        return out


class _TimedSource:
    """A feature source that records the seconds of each call."""

    def __init__(self, source):
        self._source = source
        self.name = source.name
        self.seconds: list[float] = []

    def reset(self, seed: int, dt: float, env=None, arm=None) -> None:
        self._source.reset(seed, dt, env, arm)

    def __call__(self, obs, info):
        t0 = time.perf_counter()
        out = self._source(obs, info)
        self.seconds.append(time.perf_counter() - t0)
        return out


def _cpu_seconds(pids: tuple[int, ...] = ()) -> float:
    """The processor seconds of this process (all its threads) and of the processes ``pids``
    (read from ``/proc``; those not found count nothing)."""
    total = time.process_time()
    for pid in pids:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


def _cores() -> int:
    """The processor cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _play_timed(runner: EpisodeRunner, task, images: bool, overlap: str | None = None
                ) -> tuple[dict, list[dict]]:
    """One episode as ``EpisodeRunner.run`` plays it (``overlap``: None, the spec's), with the
    stage seconds of every step."""
    env = _StageClock(runner.env_for(task.dynamics))
    source = _TimedSource(runner.source(task.spec))
    lat = task.spec.latency_steps
    res = run_episode(env, task.seed, arm=runner.arm, source=source, set_name=task.set,
                      record=False, images=images, latency_steps=lat,
                      overlap=overlap or task.spec.overlap)
    # call k of the source precedes step k (with no latency; with one, it runs during step k,
    # inside it or on the loop's worker thread); the loop's own time is the rest of the gap
    # between steps
    for row, detect in zip(env.rows, source.seconds, strict=False):
        row["detector"] = detect
        between = row.pop("between")
        row["controller"] = between if lat else max(0.0, between - detect)
    return episode_row(task, res), env.rows


def render_frames(count: int, seed: int, sets=("A", "B")):
    """``count`` fresh frames per set, rendered in this process: [(image, mask, labels)]."""
    fm = FrameMaker()
    out = []
    try:
        for s in sets:
            for i in range(count):
                f = fm.make(fm.sample(frame_rng(seed, s, i), s))
                out.append((f.image, f.mask, {**f.labels, "set": s}))
    finally:
        fm.close()
    return out


def bench_sim(frames: int, seed: int, quiet: bool) -> dict:
    fm = FrameMaker()
    cfgs = [fm.sample(frame_rng(seed, "A", i), "A") for i in range(frames)]
    fm.make(cfgs[0])  # warm-up: first texture upload, shader compile
    t0 = time.perf_counter()
    for cfg in cfgs:
        fm.make_image(cfg)
    bare = frames / (time.perf_counter() - t0)
    fm.close()
    res = {"bare_render_fps": bare}
    with tempfile.TemporaryDirectory() as tmp:
        for w in (1, 2):
            s = generate("A", frames, seed, Path(tmp) / f"w{w}", workers=w, progress=not quiet)
            res[f"generate_fps_workers_{w}"] = s.fps
            res[f"generate_ms_per_frame_workers_{w}"] = {
                k: 1000 * v for k, v in s.seconds_per_frame.items()}
    res["overhead_workers_1"] = bare / res["generate_fps_workers_1"] - 1.0
    return res


def bench_detector(frames: int, seed: int, model: str | None,
                   plugins: tuple[str, ...] = ()) -> dict:
    """The paper's AHSL (``model``, default the bundled one) against its reference and Hough,
    and the bundled ahsl-plus and wire-net and any ``plugins`` (users' own detectors) beside
    them, on the same rendered frames."""
    det = detector.load(model)
    others = {"ahsl-plus (bundled, colour frames)": detector.load_method("ahsl-plus"),
              "wire-net (bundled ONNX, colour frames)": detector.load_method("wire-net")}
    others.update((p, detector.load_method(p)) for p in plugins)  # before the frames render
    imgs = [img for img, _, _ in render_frames(max(1, frames // 2), seed)]
    return run_bench(imgs, det, rng=seed, others=others)


def bench_loop(episodes: int, seed: int, sources: tuple[str, ...] | None = None) -> dict:
    """Real-time factor of the loop in this process: oracle, ahsl-plus, wire-net (the bundled
    network) and AHSL on the same episodes, with the loop's latency (``LATENCY_STEPS``), and
    ahsl-plus without it (the world waiting for the detector), on a worker thread through the
    env step instead of inside it (``overlap="thread"``) and with its detector in a process of
    its own (``controller.vision``): the same episodes; then the oracle, ahsl-plus and
    wire-net with the robot hanging on the wire in the wind (``dynamics="hanging"``, the same
    seeds).  ``sources``: only these of the labels (default all)."""
    runner = EpisodeRunner()
    res: dict = {}
    try:
        runner.run(episode_tasks(1, seed, SourceSpec("oracle"))[0])  # warm-up
        # the oracle as the campaign plays it (no camera image), the oracle with the image
        # rendered (what a looking source pays besides its detector), ahsl-plus and AHSL
        plus0 = SourceSpec("detector", "ahsl-plus", latency_steps=0)
        plus_vp = SourceSpec("detector", "ahsl-plus", vision_process=True)
        plus = SourceSpec("detector", "ahsl-plus")
        net = SourceSpec("detector", "wire-net")
        for label, spec, images, overlap, dynamics in (
                ("oracle", SourceSpec("oracle"), False, None, "fixed"),
                ("oracle_rendered", SourceSpec("oracle"), True, None, "fixed"),
                ("ahsl-plus", plus, True, None, "fixed"),
                ("wire-net", net, True, None, "fixed"),
                ("ahsl", SourceSpec("detector", "ahsl"), True, None, "fixed"),
                ("ahsl-plus_no_latency", plus0, True, None, "fixed"),
                ("ahsl-plus_worker_thread", plus, True, "thread", "fixed"),
                ("ahsl-plus_vision_process", plus_vp, True, None, "fixed"),
                ("oracle_hanging", SourceSpec("oracle"), False, None, "hanging"),
                ("ahsl-plus_hanging", plus, True, None, "hanging"),
                ("wire-net_hanging", net, True, None, "hanging")):
            if sources is not None and label not in sources:
                continue
            pids: tuple[int, ...] = ()
            if spec.vision_process:  # its process started and warmed up outside the timing
                blank = np.zeros((IMAGE_HEIGHT, IMAGE_WIDTH, 3), np.uint8)
                process = runner.source(spec).detector
                process.detect(blank)
                pids = (process.pid,)
            cpu0 = _cpu_seconds(pids)
            played = [_play_timed(runner, t, images, overlap)
                      for t in episode_tasks(episodes, seed, spec, dynamics=dynamics)]
            cpu = _cpu_seconds(pids) - cpu0
            rows = [row for row, _ in played]
            steps = [st for _, sts in played for st in sts]
            sim_s = sum(float(r["sim_time_s"]) for r in rows)
            wall = sum(float(r["wall_s"]) for r in rows)
            cpu_step = cpu / max(len(steps), 1)
            res[label] = {"episodes": len(rows), "sim_s": sim_s, "wall_s": wall,
                          # what the host bounds: the processor time of a step, and the factor
                          # it would allow were every core busy all the time
                          "cpu_ms_per_step": 1000 * cpu_step, "cores_used": cpu / wall,
                          "cpu_bound_realtime_factor": _cores() * 0.05 / cpu_step
                          if cpu_step > 0 else None,
                          "latency_steps": spec.latency_steps,
                          "realtime_factor": sim_s / wall,
                          "realtime_factor_median": statistics.median(
                              float(r["realtime_factor"]) for r in rows),
                          "ms_per_step": 1000 * wall / (sim_s * 20),
                          "steps": len(steps),
                          "stages_ms": {k: 1000 * statistics.median(st[k] for st in steps)
                                        for k in STAGES} if steps else {}}
    finally:
        runner.close()
    ref = res.get("oracle_rendered", {}).get("realtime_factor")
    for v in res.values():  # the host's speed cancels out of this one
        v["relative_to_oracle_rendered"] = v["realtime_factor"] / ref if ref else None
    return res


def run(only: str = "all", frames: int = 40, seed: int = 2024, model: str | None = None,
        progress: bool = True, plugins: tuple[str, ...] = ()) -> dict:
    """Measure the figures ``only`` asks for (all, sim, detector, loop), print them and return
    them."""
    figures: dict = {}
    if only in ("all", "sim"):
        r = bench_sim(frames, seed, not progress)
        figures["sim"] = r
        print(f"sim: bare render loop {r['bare_render_fps']:.1f} frames/s; generate "
              f"{r['generate_fps_workers_1']:.1f} frames/s with 1 worker "
              f"({100 * r['overhead_workers_1']:.0f}% over the bare loop), "
              f"{r['generate_fps_workers_2']:.1f} frames/s with 2 workers")
        per = r["generate_ms_per_frame_workers_1"]
        print("  per frame (1 worker): " + ", ".join(f"{k} {v:.1f} ms" for k, v in per.items()))
    if only in ("all", "detector"):
        r = bench_detector(frames, seed, model, plugins)
        figures["detector"] = r
        print(r.get("table", ""))
    if only in ("all", "loop"):
        r = bench_loop(max(1, frames // 20), seed)
        figures["loop"] = r
        for k, v in r.items():
            rel = v.get("relative_to_oracle_rendered")
            print(f"loop ({k}): real-time factor {v['realtime_factor']:.2f} over {v['episodes']} "
                  f"episodes ({v['sim_s']:.1f} s simulated in {v['wall_s']:.1f} s), "
                  f"{v['ms_per_step']:.1f} ms per 50 ms control step"
                  + (f"; {rel:.2f} x the oracle with its image" if rel and k != "oracle_rendered"
                     else ""))
            if v.get("cpu_bound_realtime_factor"):
                print(f"  processor time {v['cpu_ms_per_step']:.1f} ms a step on "
                      f"{v['cores_used']:.2f} cores: with all {_cores()} cores busy, at most "
                      f"{v['cpu_bound_realtime_factor']:.2f}")
        print(stage_table(r))
    return figures


def stage_table(loop: dict) -> str:
    """The loop's stage costs, one column per source: median ms per control step."""
    labels = list(loop)
    lines = ["loop stages, median ms per control step (" + ", ".join(
        f"{k}: {loop[k].get('steps', 0)} steps" for k in labels) + "):",
             f"  {'stage':12s}" + "".join(f"{k:>25s}" for k in labels)]
    for stage, what in STAGES.items():
        vals = [loop[k].get("stages_ms", {}).get(stage, float("nan")) for k in labels]
        lines.append(f"  {stage:12s}" + "".join(f"{x:25.2f}" for x in vals) + f"   {what}")
    return "\n".join(lines)
