"""``wiregrasp bench``: speed figures, each beside the peer it is measured against in one run.

- sim: the bare render loop of the scene (apply a frame's config, render the camera's colour
  image, sky and sensor model: what any camera frame costs) against ``generate`` with 1 and with 2
  workers on the same frames (which adds the segmentation pass, labels, masks and PNG files).
- detector: the AHSL pipeline against the straightforward reference (scikit-image LBP on each
  patch and scikit-learn's ``SVC.predict``) and OpenCV's Canny + HoughLines on the same frames.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

__all__ = ["run", "bench_sim", "bench_detector", "render_frames"]


def render_frames(count: int, seed: int, sets=("A", "B")):
    """``count`` fresh frames per set, rendered in this process: [(image, mask, labels)]."""
    from sim.config import frame_rng
    from sim.frames import FrameMaker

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
    from sim.config import frame_rng
    from sim.frames import FrameMaker
    from sim.generate import generate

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


def bench_detector(frames: int, seed: int, model: str | None) -> dict:
    import detector

    det = detector.load(model)
    imgs = [img for img, _, _ in render_frames(max(1, frames // 2), seed)]
    return detector.run_bench(imgs, det, rng=seed)


def run(args) -> dict:
    figures: dict = {}
    if args.only in ("all", "sim"):
        r = bench_sim(args.frames, args.seed, args.quiet)
        figures["sim"] = r
        print(f"sim: bare render loop {r['bare_render_fps']:.1f} frames/s; generate "
              f"{r['generate_fps_workers_1']:.1f} frames/s with 1 worker "
              f"({100 * r['overhead_workers_1']:.0f}% over the bare loop), "
              f"{r['generate_fps_workers_2']:.1f} frames/s with 2 workers")
        per = r["generate_ms_per_frame_workers_1"]
        print("  per frame (1 worker): " + ", ".join(f"{k} {v:.1f} ms" for k, v in per.items()))
    if args.only in ("all", "detector"):
        r = bench_detector(args.frames, args.seed, args.model)
        figures["detector"] = r
        print(r.get("table", ""))
    return figures


