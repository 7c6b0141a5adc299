"""The ``wiregrasp`` command (docs/CONVENTIONS.md §4).

Every subcommand has ``--help``, exits 0 on success and 2 on bad usage or bad input with one line
on stderr that says what was wrong and what to do.  ``--json PATH`` writes the command's figures
as one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

import numpy as np

from conventions import atomic_write_bytes
from sim.dataset import write_png
from sim.generate import generate
from sim.selfmask import build_self_mask

from ..loop import LATENCY_STEPS
from . import bench, demo, reproduce
from .campaign import run_campaign
from .episodes import SourceSpec, run_grasp, summary_table
from .errors import USER_ERRORS, UsageError
from .evaluation import detect_images, evaluate_dataset, format_evaluation
from .methods import DEFAULT_METHOD, METHODS, PLUGIN_FORMS, TRAINABLE, is_plugin
from .threads import one_thread_per_process
from .training import train_method

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors in one line and exits 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be at least 1")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"{text!r} must be within 0 and 2**32 - 1")
    return value


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be within 0 and 1")
    return value


def _nonneg(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value >= 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number, at least 0")
    return value


def _method_type(allowed: tuple[str, ...]):
    """``--method``: one of ``allowed``, or the user's own detector as FILE.py:NAME or
    MODULE:NAME (loaded when the command runs: a bad plug-in is said then, in one line)."""
    def parse(text: str) -> str:
        if text in allowed or is_plugin(text):
            return text
        raise argparse.ArgumentTypeError(
            f"unknown method {text!r}: choose one of {', '.join(allowed)}, or give your own "
            f"detector as {PLUGIN_FORMS}")
    return parse


def _plugin_type(has: str):
    """``--method`` of a command that runs every built-in method already (``has`` says which):
    the user's own detector only."""
    def parse(text: str) -> str:
        if is_plugin(text):
            return text
        raise argparse.ArgumentTypeError(
            f"{text!r}: {has} already; --method adds your own detector, as {PLUGIN_FORMS}")
    return parse


def _method_option(sp, allowed: tuple[str, ...], what: str) -> None:
    sp.add_argument("--method", default=DEFAULT_METHOD, type=_method_type(allowed),
                    metavar="METHOD",
                    help=f"{what}: {', '.join(allowed)} (default {DEFAULT_METHOD}), or your "
                         f"own detector as {PLUGIN_FORMS} (NAME: a detector, or a function "
                         "that makes one, given --model when set)")


def _write_json(path: str | None, payload: dict) -> None:
    if path:
        atomic_write_bytes(Path(path), (json.dumps(payload, indent=2, default=float)
                                        + "\n").encode())


# Where each command writes (checked before it runs, so that a wrong path costs no work):
# options naming a file (with the ending its kind needs, if any), and the commands whose
# --out names a file of a kind; every other --out is a folder.
_FILE_OPTIONS = {"json": None, "gallery": ".png", "video": ".mp4"}
_FILE_OUT = {"train": ".npz", "self-mask": ".png"}


def _check_outputs(args: argparse.Namespace) -> None:
    """UsageError when an output path names a folder where a file goes, or a file where a
    folder goes (or a folder inside a file)."""
    files = [(f"--{k}", getattr(args, k, None), end) for k, end in _FILE_OPTIONS.items()]
    folders = []
    if getattr(args, "out", None) is not None:
        if args.command in _FILE_OUT:
            files.append(("--out", args.out, _FILE_OUT[args.command]))
        else:
            folders.append(("--out", args.out, None))
    for opt, value, _ in files:
        if value and Path(value).is_dir():
            raise UsageError(f"{opt} {value} is a folder; give the path of a file to write")
    for opt, value, _ in folders:
        if value and Path(value).exists() and not Path(value).is_dir():
            raise UsageError(f"{opt} {value} is a file; give a folder (created if missing)")
    for opt, value, _ in files + folders:
        if value:
            blocker = next((q for q in Path(value).absolute().parents
                            if q.exists() and not q.is_dir()), None)
            if blocker is not None:
                raise UsageError(f"{opt} {value}: {blocker} is a file, not a folder; give "
                                 "another path")
    for opt, value, end in files:
        if value and end and not str(value).lower().endswith(end):
            raise UsageError(f"{opt} {value}: give a path ending in {end}")


def _workers(text: str) -> int:
    value = _positive_int(text)
    if value > 64:
        raise argparse.ArgumentTypeError(f"{text!r}: at most 64 workers")
    return value


def _latency(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 20:
        raise argparse.ArgumentTypeError(f"{text!r}: give a whole number of control periods, "
                                         "0 to 20")
    return value


# ---------------------------------------------------------------------------- generate
def cmd_generate(args: argparse.Namespace) -> int:
    summary = generate(args.set, args.count, args.seed, args.out, workers=args.workers,
                       progress=not args.quiet, ray_address=args.ray)
    if summary.rendered == 0 and summary.skipped == args.count:
        print(f"{args.out} already holds this complete set ({args.count} frames); nothing to do")
    else:
        print(summary.line())
    _write_json(args.json, {
        "set": summary.set, "count": summary.count, "rendered": summary.rendered,
        "skipped": summary.skipped, "wall_s": summary.wall_s, "frames_per_s": summary.fps,
        "seconds_per_frame": summary.seconds_per_frame, "workers": args.workers,
    })
    return 0


def cmd_self_mask(args: argparse.Namespace) -> int:
    mask = build_self_mask()
    write_png(Path(args.out), mask.astype(np.uint8) * 255)
    print(f"self mask: {int(mask.sum())} of {mask.size} pixels ({100 * mask.mean():.1f}%) are the "
          f"robot's own gripper -> {args.out}")
    _write_json(args.json, {"out": str(args.out), "pixels": int(mask.sum()),
                            "share": float(mask.mean())})
    return 0


# ---------------------------------------------------------------------------- detector commands
def cmd_train(args: argparse.Namespace) -> int:
    options = {} if args.method == "ahsl-plus" else \
        {"C": args.C, "gamma": args.gamma, "grid_search": args.grid_search}
    if args.method == "ahsl":
        options.update(beta=args.beta, filter=args.filter, P=args.lbp_points, R=args.lbp_radius,
                       scaler=args.scaler, mining_rounds=args.mining_rounds,
                       mine_per_image=args.mine_per_image)
    det, frames = train_method(args.method, args.data, seed=args.seed,
                               patch_size=args.patch_size, per_image=args.per_image,
                               frames_per_set=args.frames_per_set, progress=not args.quiet,
                               **options)
    path = det.save(args.out)
    info = det.training
    if args.method == "ahsl-plus":
        print(f"trained {args.method} on {frames} frames ({info.get('n_patches')} patches; "
              f"held-out folds: patch precision {info.get('crossfit_patch_precision', 0):.3f}, "
              f"true-positive rate {info.get('crossfit_patch_tpr', 0):.3f}, frame accuracy "
              f"{info.get('train_frame_accuracy_crossfit', 0):.3f}) -> {path}")
        params = dataclasses.asdict(det.params)
    else:
        print(f"trained {args.method} on {frames} frames ({info.get('n_train')} patches, "
              f"{info.get('n_support')} support vectors) -> {path}")
        params = det.params.to_json()
    _write_json(args.json, {"model": str(path), "params": params, **info})
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    res = evaluate_dataset(args.method, args.data, args.model, args.limit,
                           progress=not args.quiet, gallery_png=args.gallery,
                           oracle_patches=args.oracle_patches)
    print(format_evaluation(res))
    if args.gallery:
        print(f"  the worst frames: {res['gallery']}")
    _write_json(args.json, res)
    return 0


def cmd_detect(args: argparse.Namespace) -> int:
    out = []
    for rec in detect_images(args.method, args.model, args.images):
        out.append(rec)
        print(json.dumps(rec))
    _write_json(args.json, {"detections": out})
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    if args.method and args.only not in ("all", "detector"):
        raise UsageError("--method adds your own detector to the detector bench: use it with "
                         "--only detector (or all)")
    figures = bench.run(args.only, args.frames, args.seed, args.model, progress=not args.quiet,
                        plugins=tuple(args.method or ()))
    _write_json(args.json, figures)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    r = reproduce.run(args.out, quick=args.quick, workers=args.workers, progress=not args.quiet)
    print((Path(args.out) / "report.md").read_text())
    print(f"reproduce: wrote table2.md, figure13.csv, figure13.png, table3.md, figure14.png, "
          f"report.md and results.json to {args.out} in {r['wall_s'] / 60:.1f} min")
    _write_json(args.json, r)
    return 0


# ---------------------------------------------------------------------------- closed loop
def _source_spec(args: argparse.Namespace) -> SourceSpec:
    spec = _features_spec(args)
    if not args.vision_process:
        return spec
    if not spec.looks:  # SourceSpec's own rule, said in the command's words
        raise UsageError(f"--vision-process runs a vision method's detector in a process of "
                         f"its own; {spec.label} reads no image (use --features detector with "
                         f"a method that looks)")
    return dataclasses.replace(spec, vision_process=True)


def _features_spec(args: argparse.Namespace) -> SourceSpec:
    errors = {"sigma_theta_deg": args.noise_theta, "sigma_lambda_px": args.noise_lambda,
              "dropout": args.dropout, "bias_theta_deg": args.bias_theta,
              "bias_lambda_px": args.bias_lambda}
    perturbed = any(v for v in errors.values())
    if args.features == "detector":
        if perturbed:
            raise UsageError("--noise-*, --dropout and --bias-* perturb the oracle's features: "
                             "use them with --features oracle")
        if args.model is not None and args.method not in TRAINABLE and \
                not is_plugin(args.method):
            raise UsageError(f"--model is for trained methods ({', '.join(TRAINABLE)}) and "
                             f"plug-ins; {args.method} has no model file")
        return SourceSpec("detector", args.method, args.model, latency_steps=args.latency_steps)
    if args.model is not None or args.method != DEFAULT_METHOD:
        raise UsageError("--method and --model choose the detector: use them with "
                         "--features detector")
    if perturbed:
        return SourceSpec("perturbed", **errors, latency_steps=args.latency_steps)
    return SourceSpec("oracle", latency_steps=args.latency_steps)


def cmd_grasp(args: argparse.Namespace) -> int:
    spec = _source_spec(args)
    sets = ("A", "B") if args.set == "AB" else (args.set,)
    out = Path(args.out)
    _, _, summary = run_grasp(spec, args.episodes, args.seed, out, workers=args.workers,
                              sets=sets, video=args.video, progress=not args.quiet,
                              ray_address=args.ray)
    print(summary_table(spec.label, summary))
    print(f"per-episode rows: {out / 'episodes.csv'}; summary: {out / 'summary.json'}"
          + (f"; video of episode 0: {args.video}" if args.video else ""))
    _write_json(args.json, summary)
    return 0


def cmd_campaign(args: argparse.Namespace) -> int:
    res = run_campaign(args.out, episodes=args.episodes, seed=args.seed, workers=args.workers,
                       quick=args.quick, progress=not args.quiet, ray_address=args.ray,
                       tolerance_episodes=args.tolerance_episodes,
                       plugins=tuple(args.method or ()))
    print((Path(args.out) / "campaign.md").read_text())
    print(f"campaign: wrote campaign.md, campaign.csv, campaign.json and tolerance.png to "
          f"{args.out} in {res['wall_s'] / 60:.1f} min")
    _write_json(args.json, res)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    demo.run(args.out, frames=args.frames, seed=args.seed, episodes=args.episodes,
             workers=args.workers, progress=not args.quiet)
    return 0


# ---------------------------------------------------------------------------- parser
def _ray_option(sp) -> None:
    sp.add_argument("--ray", metavar="ADDRESS", default=None,
                    help="run on an existing Ray cluster (e.g. 'auto' or HOST:6379) instead of "
                         "local worker processes; needs the 'ray' extra")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="wiregrasp", description="wiregrasp: a simulated visual-servo grasping "
                "testbed for power-line inspection robots (see docs/CONVENTIONS.md §4)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    def common(sp, json_help="write the command's figures as one JSON object"):
        sp.add_argument("--json", metavar="PATH", help=json_help)
        sp.add_argument("--quiet", action="store_true", help="no progress bars")

    g = sub.add_parser("generate", help="render a labelled data set (docs/CONVENTIONS.md §3)")
    g.add_argument("--set", required=True, choices=["A", "B"],
                   help="A: older, weathered wire; B: newer, bright wire")
    g.add_argument("--count", required=True, type=_positive_int, help="number of frames")
    g.add_argument("--seed", required=True, type=_seed, help="seed of the set")
    g.add_argument("--out", required=True, help="directory of the set (created, or resumed)")
    g.add_argument("--workers", type=_workers, default=1,
                   help="worker processes, each with its own renderer (default 1)")
    _ray_option(g)
    common(g)
    g.set_defaults(func=cmd_generate)

    sm = sub.add_parser("self-mask", help="render the robot's camera-frame self mask (the pixels "
                                          "every vision method disregards) from the arm model")
    sm.add_argument("--out", default="assets/robot/self_mask.png",
                    help="PNG to write (default assets/robot/self_mask.png, the shipped one, "
                         "from a checkout)")
    common(sm)
    sm.set_defaults(func=cmd_self_mask)

    t = sub.add_parser("train", help="train a detector on generated data sets")
    t.add_argument("--data", required=True, nargs="+", metavar="DIR", help="data set(s)")
    t.add_argument("--out", required=True, metavar="MODEL", help="model file to write (.npz)")
    t.add_argument("--method", default=DEFAULT_METHOD, choices=TRAINABLE,
                   help=f"detector method to train (default {DEFAULT_METHOD}; its options are "
                        "chosen on held-out folds: the SVM options below are for ahsl and "
                        "hog-svm)")
    t.add_argument("--beta", type=_fraction, default=0.2,
                   help="mixing coefficient of global features, eq. 12 (default 0.2)")
    t.add_argument("--filter", choices=["adaptive", "adaptive-abs", "fixed", "off"],
                   default="adaptive",
                   help="homomorphic filter: adaptive c read on the log-magnitude spectrum "
                        "(default), adaptive c read on |F|, fixed c = 0.9, or none (Table II)")
    t.add_argument("--patch-size", type=_positive_int, default=12, help="patch side m (px)")
    t.add_argument("--lbp-points", type=_positive_int, default=16, help="LBP P (default 16)")
    t.add_argument("--lbp-radius", type=float, default=2.0, help="LBP R (default 2)")
    t.add_argument("--C", type=float, default=None, help="SVM C (default: the model's)")
    t.add_argument("--gamma", type=float, default=None, help="RBF gamma (default: the model's)")
    t.add_argument("--grid-search", action=argparse.BooleanOptionalAction, default=True,
                   help="choose the SVM's (C, gamma) by cross-validated grid search (default; "
                        "--no-grid-search keeps --C and --gamma, or the paper's (2.0, 45.2), "
                        "which belong to the paper's feature scaling, not this one's)")
    t.add_argument("--scaler", choices=["balanced", "standard", "none"], default="balanced",
                   help="feature scaling stored in the model (default balanced: each column to "
                        "unit spread, times its group's weight beta or 1 - beta)")
    t.add_argument("--per-image", type=_positive_int, default=24,
                   help="training patches drawn per frame for the first fit (default 24)")
    t.add_argument("--mining-rounds", type=int, choices=range(0, 6), default=0, metavar="K",
                   help="rounds of hard-negative mining on the training frames (default 0)")
    t.add_argument("--mine-per-image", type=_positive_int, default=6,
                   help="hard negatives added per frame and round (default 6)")
    t.add_argument("--frames-per-set", type=_positive_int, default=None, metavar="N",
                   help="use only the first N frames of each data set")
    t.add_argument("--seed", type=_seed, default=0, help="seed of patch sampling and training")
    common(t)
    t.set_defaults(func=cmd_train)

    e = sub.add_parser("evaluate",
                       help="accuracy (docs/CONVENTIONS.md §1) of a method on a data set")
    e.add_argument("--data", required=True, metavar="DIR")
    e.add_argument("--model", metavar="MODEL", help="model file (default: the bundled one)")
    _method_option(e, METHODS, "detection method")
    e.add_argument("--limit", type=_positive_int, default=None, help="first N frames only")
    e.add_argument("--oracle-patches", action="store_true",
                   help="patch methods: label the grid patches from the wire mask (a perfect "
                        "classifier) and score the method's own line step on them: its ceiling")
    e.add_argument("--gallery", metavar="PNG", default=None,
                   help="draw the worst frames (true and detected lines, positive patches, "
                        "inliers, why each is wrong) into this PNG")
    common(e)
    e.set_defaults(func=cmd_evaluate)

    d = sub.add_parser("detect", help="detect the wire in images: one JSON line per image")
    d.add_argument("images", nargs="+", metavar="IMAGE")
    d.add_argument("--model", metavar="MODEL", help="model file (default: the bundled one)")
    _method_option(d, tuple(m for m in METHODS if m != "rangefinder"), "vision method")
    common(d)
    d.set_defaults(func=cmd_detect)

    b = sub.add_parser("bench", help="speed figures, each beside its peer in the same run")
    b.add_argument("--only", choices=["all", "detector", "sim", "loop"], default="all",
                   help="which figures to measure (default all)")
    b.add_argument("--frames", type=_positive_int, default=40,
                   help="frames per measurement (default 40; the loop plays frames / 20 "
                        "episodes per feature source)")
    b.add_argument("--model", metavar="MODEL", help="model file (default: the bundled one)")
    b.add_argument("--method", action="append", metavar="PLUGIN",
                   type=_plugin_type("the detector bench times ahsl-plus, AHSL and Hough"),
                   help=f"also time your own detector on the same frames ({PLUGIN_FORMS}); "
                        "repeatable")
    b.add_argument("--seed", type=_seed, default=2024, help="seed of the rendered frames")
    common(b)
    b.set_defaults(func=cmd_bench)

    r = sub.add_parser("reproduce",
                       help="the paper's Table II, Figure 13 and Table III on synthetic A and B")
    r.add_argument("--out", required=True, help="report folder (data sets go in DIR/data)")
    r.add_argument("--quick", action="store_true",
                   help="small sets (all 21 values of beta kept), a few minutes")
    r.add_argument("--workers", type=_workers, default=2,
                   help="worker processes for generating the sets (default 2)")
    common(r)
    r.set_defaults(func=cmd_reproduce)

    gr = sub.add_parser("grasp", help="closed-loop grasp episodes with one feature source")
    gr.add_argument("--episodes", type=_positive_int, default=20, help="episodes (default 20)")
    gr.add_argument("--seed", type=_seed, default=0,
                    help="episode i plays env seed SEED + i (default 0)")
    gr.add_argument("--features", choices=["detector", "oracle"], default="detector",
                    help="detector: --method on every frame; oracle: the ground truth "
                         "(default detector)")
    _method_option(gr, METHODS, "detection method with --features detector")
    gr.add_argument("--model", metavar="MODEL",
                    help="model file of a trained method (default: the bundled one)")
    gr.add_argument("--set", choices=["A", "B", "AB"], default="AB",
                    help="conditions of set A, set B, or alternating A, B, A, ... (default AB)")
    gr.add_argument("--noise-theta", type=_nonneg, default=0.0, metavar="DEG",
                    help="oracle: Gaussian noise on theta (standard deviation, degrees)")
    gr.add_argument("--noise-lambda", type=_nonneg, default=0.0, metavar="PX",
                    help="oracle: Gaussian noise on lambda (standard deviation, pixels)")
    gr.add_argument("--dropout", type=_fraction, default=0.0,
                    help="oracle: fraction of frames reported as 'no wire'")
    gr.add_argument("--bias-theta", type=float, default=0.0, metavar="DEG",
                    help="oracle: constant error added to theta (degrees)")
    gr.add_argument("--bias-lambda", type=float, default=0.0, metavar="PX",
                    help="oracle: constant error added to lambda (pixels)")
    gr.add_argument("--latency-steps", type=_latency, default=LATENCY_STEPS, metavar="N",
                    help="control periods (50 ms) from a frame to its features reaching the "
                         f"controller (default {LATENCY_STEPS}; 0: the world waits for the "
                         "detector)")
    gr.add_argument("--vision-process", action="store_true",
                    help="run the detector in a process of its own beside the env (the same "
                         "features, frame for frame; one episode runner: --workers 1)")
    gr.add_argument("--workers", type=_workers, default=1,
                    help="worker processes, each with its own renderer (default 1)")
    gr.add_argument("--out", default="out/grasp",
                    help="folder for episodes.csv and summary.json (default out/grasp)")
    gr.add_argument("--video", metavar="PATH", help="MP4 of episode 0, lines and state drawn")
    _ray_option(gr)
    common(gr)
    gr.set_defaults(func=cmd_grasp)

    c = sub.add_parser("campaign", help="every method in the closed loop on the same episodes, "
                                        "with the error tolerance of the grasp")
    c.add_argument("--out", required=True, help="report folder (campaign.md, campaign.csv, "
                                                "campaign.json, tolerance.png, data/)")
    c.add_argument("--episodes", type=_positive_int, default=100,
                   help="episodes per method, half under set A's conditions, half under B's "
                        "(default 100)")
    c.add_argument("--tolerance-episodes", type=_positive_int, default=None, metavar="M",
                   help="episodes per tolerance level (default: min(episodes, 40))")
    c.add_argument("--seed", type=_seed, default=5000, help="episode i plays env seed SEED + i "
                                                            "(default 5000)")
    c.add_argument("--workers", type=_workers, default=1,
                   help="worker processes, each with its own renderer (default 1)")
    c.add_argument("--quick", action="store_true",
                   help="2 episodes per method, a few tolerance levels, 12 still frames a set")
    c.add_argument("--method", action="append", metavar="PLUGIN",
                   type=_plugin_type("the campaign plays every method"),
                   help=f"also play and score your own detector ({PLUGIN_FORMS}; NAME: a "
                        "detector or a function that makes one); repeatable")
    _ray_option(c)
    common(c)
    c.set_defaults(func=cmd_campaign)

    m = sub.add_parser("demo", help="the main job on defaults (see the README)")
    m.add_argument("--out", default="out/demo", help="report folder (default out/demo)")
    m.add_argument("--frames", type=_positive_int, default=12,
                   help="frames per set (default 12)")
    m.add_argument("--seed", type=_seed, default=7, help="seed (default 7)")
    m.add_argument("--episodes", type=_positive_int, default=10,
                   help="closed-loop grasp episodes with ahsl-plus in the loop (default 10)")
    m.add_argument("--workers", type=_workers, default=min(2, os.cpu_count() or 1),
                   help="worker processes for the episodes (default: 2, or 1 on one core)")
    common(m)
    m.set_defaults(func=cmd_demo)
    return p


# What an interrupted command leaves behind, and what to do about it.
_INTERRUPTED = {
    "generate": "the frames rendered so far are kept: run the same command again to resume",
    "reproduce": "the complete data sets are kept and reused by the next run; the report was "
                 "not written: run the same command again",
    "campaign": "the complete still-frame sets and the episodes played are kept and reused by "
                "the next run; the report was not written: run the same command again",
    "grasp": "the episodes played are kept (episodes.partial.jsonl in the --out folder): run "
             "the same command again to play the rest",
    "demo": "the complete frame sets are kept and reused by the next run; the report was not "
            "finished: run the same command again",
}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    prog = f"wiregrasp {args.command}"
    one_thread_per_process()
    try:
        _check_outputs(args)
        return int(args.func(args) or 0)
    except USER_ERRORS as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error of ours
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        left = _INTERRUPTED.get(args.command, "no partial output was written (files are "
                                "written whole or not at all)")
        print(f"{prog}: interrupted; {left}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{prog}: error: {exc.strerror or exc} ({exc.filename or ''}); check the path and "
              "free space", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
