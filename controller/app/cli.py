"""The ``wiregrasp`` command (docs/CONVENTIONS.md §4): parses and dispatches.

Every subcommand has ``--help``, exits 0 on success and 2 on bad usage or bad input with one line
on stderr that says what was wrong and what to do.  ``--json PATH`` writes the command's figures
as one JSON object.  The methods a subcommand takes, their help and its errors come from the
registry (:mod:`detector.registry`); ``train``'s options from the trainable methods' options
dataclasses (:mod:`detector.options`), so their defaults are the Python face's.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import os
import sys
from pathlib import Path

import numpy as np

from conventions import IMAGE_HEIGHT, IMAGE_WIDTH, atomic_write_bytes
from detector import DEFAULT_METHOD, method_names, resolve
from detector.registry import USER_FORMS, is_user_method
from detector.samples import POOL_PER_IMAGE
from sim.config import MOTIONS, GenerationOptions
from sim.dataset import write_png
from sim.generate import generate
from sim.selfmask import build_self_mask

from ..loop import LATENCY_STEPS
from . import bench, demo, reproduce
from .campaign import CAMPAIGN_SOURCES, run_campaign
from .episodes import SourceSpec, run_grasp, summary_table
from .errors import USER_ERRORS, UsageError
from .evaluation import detect_images, evaluate_dataset, format_evaluation
from .export import FORMATS, export_dataset
from .gate import GATE_EPISODES, gate_summary
from .swing import format_swing, run_swing
from .threads import one_thread_per_process
from .training import train_method
from .worldstats import contact_sheet, format_world, world_figures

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
    """``--method``: one of ``allowed``, or the user's own method: a detector as FILE.py:NAME
    or MODULE:NAME, an ONNX model as onnx:PATH (loaded when the command runs: a bad one is
    said then, in one line, before any work)."""
    def parse(text: str) -> str:
        if text in allowed or is_user_method(text):
            return text
        raise argparse.ArgumentTypeError(
            f"unknown method {text!r}: choose one of {', '.join(allowed)}, or give "
            f"{USER_FORMS}")
    return parse


def _plugin_type(has: str):
    """``--method`` of a command that runs every built-in method already (``has`` says which):
    the user's own method only."""
    def parse(text: str) -> str:
        if is_user_method(text):
            return text
        raise argparse.ArgumentTypeError(
            f"{text!r}: {has} already; --method adds {USER_FORMS}")
    return parse


def _method_option(sp, allowed: tuple[str, ...], what: str) -> None:
    sp.add_argument("--method", default=DEFAULT_METHOD, type=_method_type(allowed),
                    metavar="METHOD",
                    help=f"{what}: {', '.join(allowed)} (default {DEFAULT_METHOD}), or "
                         f"{USER_FORMS} (a detector's NAME: a detector, or a function that "
                         "makes one, given --model when set)")


def _write_json(path: str | None, payload: dict) -> None:
    if path:
        atomic_write_bytes(Path(path), (json.dumps(payload, indent=2, default=float)
                                        + "\n").encode())


# Where each command writes (checked before it runs, so that a wrong path costs no work):
# options naming a file (with the ending its kind needs, if any), and the commands whose
# --out names a file of a kind; every other --out is a folder.
_FILE_OPTIONS = {"json": None, "gallery": ".png", "video": ".mp4"}
_FILE_OUT = {"train": ".npz", "self-mask": ".png", "export": ".json"}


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
        if opt == "--out" and args.command == "train":
            end = Path(resolve(args.method).model_file or end).suffix or end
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
                       opts=GenerationOptions(motion=args.motion), progress=not args.quiet,
                       ray_address=args.ray)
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
    det, frames = train_method(args.method, args.data, seed=args.seed, per_image=args.per_image,
                               frames_per_set=args.frames_per_set, progress=not args.quiet,
                               **_train_options(args))
    path = det.save(args.out)
    info = det.training
    if args.method == "wire-net":
        acc = info.get("holdout_frame_accuracy")
        print(f"trained {args.method} on {frames} frames ({info.get('n_train')} to learn from, "
              f"{info.get('n_holdout')} held out; {info.get('epochs_run')} epochs, the best "
              f"{info.get('best_epoch')}; held out: patch F1 "
              f"{info.get('holdout_patch_f1', 0):.3f}, map IoU {info.get('holdout_iou', 0):.3f}"
              + ("" if acc is None else f", frame accuracy {acc:.3f}")
              + f"; {info.get('seconds', 0) / 60:.1f} min) -> {path}")
    elif args.method == DEFAULT_METHOD:
        print(f"trained {args.method} on {frames} frames ({info.get('n_patches')} patches; "
              f"held-out folds: patch precision {info.get('crossfit_patch_precision', 0):.3f}, "
              f"true-positive rate {info.get('crossfit_patch_tpr', 0):.3f}, frame accuracy "
              f"{info.get('train_frame_accuracy_crossfit', 0):.3f}) -> {path}")
    else:
        print(f"trained {args.method} on {frames} frames ({info.get('n_train')} patches, "
              f"{info.get('n_support')} support vectors) -> {path}")
    _write_json(args.json, {"model": str(path), "params": dataclasses.asdict(det.params),
                            **info})
    return 0


def _cli_fields(method: str) -> list[dataclasses.Field]:
    """The fields of ``method``'s training options that are on the command line."""
    return [f for f in dataclasses.fields(resolve(method).options) if f.metadata.get("flag")]


def _train_options(args: argparse.Namespace) -> dict:
    """The training options given on the command line, for ``args.method``; UsageError for
    one the method does not take."""
    mine = {f.name for f in _cli_fields(args.method)}
    flags = {f.name: f.metadata["flag"] for m in method_names(trainable=True)
             for f in _cli_fields(m)}
    given = {name: getattr(args, name) for name in flags if hasattr(args, name)}
    other = [flags[name] for name in given if name not in mine]
    if other:
        takes = ", ".join(sorted(flags[n] for n in mine)) or "none of its own"
        raise UsageError(f"{other[0]} is not an option of {args.method} (its options: {takes})")
    return given


def cmd_evaluate(args: argparse.Namespace) -> int:
    res = evaluate_dataset(args.method, args.data, args.model, args.limit,
                           progress=not args.quiet, gallery_png=args.gallery,
                           oracle_patches=args.oracle_patches)
    print(format_evaluation(res))
    if res.get("note"):
        print(f"note: {res['note']}", file=sys.stderr)
    if args.gallery:
        print(f"  the frames it gets wrong: {res['gallery']}" if res["gallery"] else
              "  no frame is wrong: no gallery written")
    _write_json(args.json, res)
    return 0


def cmd_detect(args: argparse.Namespace) -> int:
    out = []
    for rec in detect_images(args.method, args.model, args.images):
        out.append(rec)
        print(json.dumps(rec))
    _write_json(args.json, {"detections": out})
    return 0


def cmd_swing(args: argparse.Namespace) -> int:
    res = run_swing(args.out, seeds=args.seeds, seed=args.seed, progress=not args.quiet)
    print(format_swing(res))
    print(f"figures: {Path(args.out) / 'swing.json'}; plot: {Path(args.out) / 'swing.png'}")
    _write_json(args.json, res["summary"])
    return 0


def cmd_world(args: argparse.Namespace) -> int:
    figures = []
    for d in args.data:
        res = world_figures(d, args.limit, progress=not args.quiet)
        print(format_world(res))
        figures.append(res)
    out = {"sets": figures}
    if args.sheet:
        out["sheet"] = contact_sheet(args.data[0], args.sheet, args.frames, args.beside)
        what = f"beside {args.beside}" if args.beside else "alone"
        print(f"contact sheet: {out['sheet']['frames']} frames of {args.data[0]} ({what}) -> "
              f"{args.sheet}")
    _write_json(args.json, out)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    res = export_dataset(args.data, args.out, args.format, progress=not args.quiet)
    print(f"export: {res['images']} frames of set {res['set']} as COCO instance segmentation, "
          f"{res['annotations']} wire annotations (category '{res['category']}') -> "
          f"{res['out']}")
    _write_json(args.json, res)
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
        record = resolve(args.method)
        if args.model is not None and not record.takes_model:
            raise UsageError(f"--model is for trained methods "
                             f"({', '.join(method_names(trainable=True))}) and plug-ins; "
                             f"{record.no_model_file}")
        return SourceSpec("detector", args.method, args.model, latency_steps=args.latency_steps)
    if args.model is not None or args.method != DEFAULT_METHOD:
        raise UsageError("--method and --model choose the detector: use them with "
                         "--features detector")
    if perturbed:
        return SourceSpec("perturbed", **errors, latency_steps=args.latency_steps)
    return SourceSpec("oracle", latency_steps=args.latency_steps)


def cmd_grasp(args: argparse.Namespace) -> int:
    if args.wind is not None and args.dynamics != "hanging":
        raise UsageError("--wind needs --dynamics hanging (the fixed world has no wind)")
    spec = _source_spec(args)
    sets = ("A", "B") if args.set == "AB" else (args.set,)
    out = Path(args.out)
    _, _, summary = run_grasp(spec, args.episodes, args.seed, out, workers=args.workers,
                              sets=sets, video=args.video, progress=not args.quiet,
                              ray_address=args.ray, dynamics=args.dynamics,
                              wind_mps=args.wind)
    print(summary_table(spec.label, summary))
    print(f"per-episode rows: {out / 'episodes.csv'}; summary: {out / 'summary.json'}"
          + (f"; video of episode 0: {args.video}" if args.video else ""))
    _write_json(args.json, summary)
    return 0


def cmd_campaign(args: argparse.Namespace) -> int:
    if args.gate and args.quick:
        raise UsageError("--gate and --quick size the run two ways: choose one")
    if args.gate and args.tolerance_episodes is not None:
        raise UsageError("--gate runs no tolerance study: leave out --tolerance-episodes")
    only = set(args.only or CAMPAIGN_SOURCES)
    episodes = args.episodes or (GATE_EPISODES if args.gate else _default(run_campaign,
                                                                          "episodes"))
    res = run_campaign(args.out, episodes=episodes, seed=args.seed, workers=args.workers,
                       quick=args.quick, progress=not args.quiet, ray_address=args.ray,
                       sources=tuple(n for n in CAMPAIGN_SOURCES if n in only),
                       tolerance_episodes=args.tolerance_episodes,
                       tolerance=not args.gate, still=not args.gate,
                       plugins=tuple(args.method or ()), baseline=args.baseline,
                       dynamics=args.dynamics)
    print((Path(args.out) / "campaign.md").read_text())
    files = ["campaign.md", "campaign.csv", "campaign.json"] + (
        [] if args.gate else ["tolerance.png"])
    print(f"campaign: wrote {', '.join(files[:-1])} and {files[-1]} to {args.out} in "
          f"{res['wall_s'] / 60:.1f} min")
    _write_json(args.json, res)
    gate = res.get("gate")
    if gate is None:
        return 0
    print(gate_summary(gate))
    return 0 if gate["passed"] else 1


def cmd_demo(args: argparse.Namespace) -> int:
    demo.run(args.out, frames=args.frames, seed=args.seed, episodes=args.episodes,
             workers=args.workers, progress=not args.quiet)
    return 0


# ---------------------------------------------------------------------------- parser
_DESCRIPTION = (
    "wiregrasp: a simulated visual-servo grasping testbed for power-line inspection robots. "
    f"Frames are {IMAGE_WIDTH} x {IMAGE_HEIGHT} RGB, as the hand-eye camera sees them; a "
    "detection is the wire's image line: theta_deg (the angle from the image's vertical "
    "midline, positive when the top leans right) and lambda_px (the centre column minus where "
    "the line crosses the centre row), or found false with theta 0 and lambda 1000. The whole "
    "contract is docs/CONVENTIONS.md of the source distribution.")


def _common(sp, json_help: str = "write the command's figures as one JSON object") -> None:
    sp.add_argument("--json", metavar="PATH", help=json_help)
    sp.add_argument("--quiet", action="store_true", help="no progress bars")


def _ray_option(sp) -> None:
    sp.add_argument("--ray", metavar="ADDRESS", default=None,
                    help="run on an existing Ray cluster (e.g. 'auto' or HOST:6379) instead of "
                         "local worker processes; needs the 'ray' extra")


def _workers_option(sp, default: int = 1, what: str = "") -> None:
    sp.add_argument("--workers", type=_workers, default=default,
                    help=f"worker processes, each with its own renderer (default {default}"
                         f"{what})")


def _add_generate(sub) -> None:
    g = sub.add_parser("generate", help="render a labelled data set (docs/CONVENTIONS.md §3)")
    g.add_argument("--set", required=True, choices=["A", "B"],
                   help="A: older, weathered wire; B: newer, bright wire")
    g.add_argument("--count", required=True, type=_positive_int, help="number of frames")
    g.add_argument("--seed", required=True, type=_seed, help="seed of the set")
    g.add_argument("--out", required=True, help="directory of the set (created, resumed, or "
                                                "grown to --count)")
    g.add_argument("--motion", choices=MOTIONS, default="still",
                   help="still: the robot's base fixed and the wire at rest (default); hanging: "
                        "each frame an instant of the robot hanging on the wire, the wind "
                        "drawn, the wire vibrating and the chassis swinging, both blurring the "
                        "frame by their motion and recorded per frame (docs/world.md)")
    _workers_option(g)
    _ray_option(g)
    _common(g)
    g.set_defaults(func=cmd_generate)


def _add_self_mask(sub) -> None:
    sm = sub.add_parser("self-mask", help="render the robot's camera-frame self mask (the "
                                          "pixels every vision method disregards) from the "
                                          "arm model")
    sm.add_argument("--out", default="assets/robot/self_mask.png",
                    help="PNG to write (default assets/robot/self_mask.png, the shipped one, "
                         "from a checkout)")
    _common(sm)
    sm.set_defaults(func=cmd_self_mask)


def _default(fn, name: str):
    """The default of ``fn``'s parameter ``name``: the Python face's, which the command's
    option then shows and uses (one place for it)."""
    return inspect.signature(fn).parameters[name].default


_KIND_TYPES = {"fraction": _fraction, "count": _positive_int, "number": float}


def _train_flag(t, fields: list[tuple[str, dataclasses.Field]]) -> None:
    """One ``train`` option shared by the trainable methods whose options have it
    (``fields``: (method, field) pairs), its default said per method."""
    f = fields[0][1]
    meta = f.metadata
    defaults = {m: fld.default for m, fld in fields}
    said = ("" if all(v is None for v in defaults.values()) else
            f"; default {f.default}" if len(set(map(repr, defaults.values()))) == 1
            else "; default " + ", ".join(f"{v} for {m}" for m, v in defaults.items()))
    kw = {"dest": f.name, "default": argparse.SUPPRESS,
          "help": f"{meta['help']} ({', '.join(m for m, _ in fields)}{said})"}
    if meta["kind"] == "switch":
        kw["action"] = argparse.BooleanOptionalAction
    elif meta["kind"] == "choice":
        kw["choices"] = meta["choices"]
    elif meta["kind"] == "rounds":
        kw.update(type=int, choices=range(0, 6), metavar="K")
    else:
        kw["type"] = _KIND_TYPES.get(meta["kind"], float)
    t.add_argument(meta["flag"], **kw)


def _add_train(sub) -> None:
    trainable = method_names(trainable=True)
    t = sub.add_parser("train", help="train a detector on generated data sets")
    t.add_argument("--data", required=True, nargs="+", metavar="DIR", help="data set(s)")
    t.add_argument("--out", required=True, metavar="MODEL",
                   help="model file to write (.onnx for wire-net, .npz for the others)")
    t.add_argument("--method", default=DEFAULT_METHOD, choices=trainable,
                   help=f"detector method to train (default {DEFAULT_METHOD}, whose options are "
                        "chosen on held-out folds of the training frames: it takes none of "
                        "the options below)")
    by_flag: dict[str, list] = {}
    for m in trainable:
        for f in _cli_fields(m):
            by_flag.setdefault(f.metadata["flag"], []).append((m, f))
    for fields in by_flag.values():
        _train_flag(t, fields)
    t.add_argument("--per-image", type=_positive_int, default=POOL_PER_IMAGE,
                   help="random patches drawn per frame into the training pool, and the SVM "
                        f"methods' first fit (default {POOL_PER_IMAGE})")
    t.add_argument("--frames-per-set", type=_positive_int, default=None, metavar="N",
                   help="use only the first N frames of each data set")
    t.add_argument("--seed", type=_seed, default=0, help="seed of patch sampling and training")
    _common(t)
    t.set_defaults(func=cmd_train)


def _add_evaluate(sub) -> None:
    e = sub.add_parser("evaluate",
                       help="accuracy (docs/CONVENTIONS.md §1) of a method on a data set")
    e.add_argument("--data", required=True, metavar="DIR")
    e.add_argument("--model", metavar="MODEL", help="model file (default: the bundled one)")
    _method_option(e, method_names(), "detection method")
    e.add_argument("--limit", type=_positive_int, default=None, help="first N frames only")
    e.add_argument("--oracle-patches", action="store_true",
                   help="patch methods (" + ", ".join(method_names(patch_grid=True)) + "): "
                        "label the grid patches from the wire mask (a perfect classifier) and "
                        "score the method's own line step on them: its ceiling")
    e.add_argument("--gallery", metavar="PNG", default=None,
                   help="draw the frames it gets wrong (true and detected lines, positive "
                        "patches, inliers, why each is wrong) into this PNG")
    _common(e)
    e.set_defaults(func=cmd_evaluate)


def _add_detect(sub) -> None:
    d = sub.add_parser("detect", help="detect the wire in images: one JSON line per image")
    d.add_argument("images", nargs="+", metavar="IMAGE",
                   help=f"image files of the hand-eye camera, {IMAGE_WIDTH} x {IMAGE_HEIGHT}")
    d.add_argument("--model", metavar="MODEL", help="model file (default: the bundled one)")
    _method_option(d, method_names(reads="image"), "vision method")
    _common(d)
    d.set_defaults(func=cmd_detect)


def _add_world(sub) -> None:
    w = sub.add_parser("world", help="the world's figures of data sets: background clutter "
                                     "(edge density, smooth share), wire contrast and widths")
    w.add_argument("--data", required=True, nargs="+", metavar="DIR", help="data set(s)")
    w.add_argument("--limit", type=_positive_int, default=None, help="first N frames only")
    w.add_argument("--sheet", metavar="PNG", help="also draw a contact sheet of the first "
                                                  "--data set's first frames")
    w.add_argument("--frames", type=_positive_int, default=24,
                   help="frames on the contact sheet (default: 24)")
    w.add_argument("--beside", metavar="DIR", help="on the sheet, each frame beside the same "
                                                   "frame of this set (same set and seed, "
                                                   "e.g. of another world)")
    _common(w)
    w.set_defaults(func=cmd_world)


def _add_swing(sub) -> None:
    w = sub.add_parser("swing", help="the hanging robot's swing in the sim (let go, after the "
                                     "arm moves, in steady crosswinds) against the pendulum "
                                     "estimate")
    w.add_argument("--seeds", type=_positive_int, default=5,
                   help="episodes per condition (default 5)")
    w.add_argument("--seed", type=_seed, default=0, help="the first episode's seed (default 0)")
    w.add_argument("--out", default="out/swing",
                   help="folder for swing.json and swing.png (default out/swing)")
    _common(w)
    w.set_defaults(func=cmd_swing)


def _add_export(sub) -> None:
    x = sub.add_parser("export", help="a data set in a format other tools read: COCO instance "
                                      "segmentation of the visible wire, with every label")
    x.add_argument("--format", required=True, choices=FORMATS,
                   help="coco: one JSON file, every frame an image, the visible wire of each "
                        "wire frame an annotation (RLE mask) with the frame's labels as "
                        "attributes")
    x.add_argument("--data", required=True, metavar="DIR", help="the data set")
    x.add_argument("--out", required=True, metavar="FILE.json",
                   help="file to write (whole or not at all)")
    _common(x)
    x.set_defaults(func=cmd_export)


def _add_bench(sub) -> None:
    b = sub.add_parser("bench", help="speed figures, each beside its peer in the same run")
    b.add_argument("--only", choices=["all", "detector", "sim", "loop"], default="all",
                   help="which figures to measure (default all)")
    frames = _default(bench.run, "frames")
    b.add_argument("--frames", type=_positive_int, default=frames,
                   help=f"frames per measurement (default {frames}; the loop plays frames / 20 "
                        "episodes per feature source)")
    b.add_argument("--model", metavar="MODEL", help="model file (default: the bundled one)")
    b.add_argument("--method", action="append", metavar="PLUGIN",
                   type=_plugin_type("the detector bench times ahsl-plus, AHSL and Hough"),
                   help=f"also time {USER_FORMS}, on the same frames; repeatable")
    b.add_argument("--seed", type=_seed, default=_default(bench.run, "seed"),
                   help="seed of the rendered frames")
    _common(b)
    b.set_defaults(func=cmd_bench)


def _add_reproduce(sub) -> None:
    r = sub.add_parser("reproduce",
                       help="the paper's Table II, Figure 13 and Table III on synthetic A and B")
    r.add_argument("--out", required=True, help="report folder (data sets go in DIR/data)")
    r.add_argument("--quick", action="store_true",
                   help="small sets (all 21 values of beta kept), a few minutes")
    r.add_argument("--workers", type=_workers, default=2,
                   help="worker processes for generating the sets (default 2)")
    _common(r)
    r.set_defaults(func=cmd_reproduce)


def _add_grasp(sub) -> None:
    gr = sub.add_parser("grasp", help="closed-loop grasp episodes with one feature source")
    gr.add_argument("--episodes", type=_positive_int, default=20, help="episodes (default 20)")
    gr.add_argument("--seed", type=_seed, default=0,
                    help="episode i plays env seed SEED + i (default 0)")
    gr.add_argument("--features", choices=["detector", "oracle"], default="detector",
                    help="detector: --method on every frame; oracle: the ground truth "
                         "(default detector)")
    _method_option(gr, method_names(), "detection method with --features detector")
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
    gr.add_argument("--dynamics", choices=["fixed", "hanging"], default="fixed",
                    help="fixed: the arm's base welded to the world, the wire still; hanging: "
                         "the robot hangs on the wire and swings, the wind blows, the wire "
                         "vibrates (default fixed)")
    gr.add_argument("--wind", type=_nonneg, default=None, metavar="MPS",
                    help="with --dynamics hanging: the mean wind at the robot, m/s (default: "
                         "drawn per episode from calm to 10.7 m/s)")
    _workers_option(gr)
    gr.add_argument("--out", default="out/grasp",
                    help="folder for episodes.csv and summary.json (default out/grasp)")
    gr.add_argument("--video", metavar="PATH", help="MP4 of episode 0, lines and state drawn")
    _ray_option(gr)
    _common(gr)
    gr.set_defaults(func=cmd_grasp)


def _add_campaign(sub) -> None:
    c = sub.add_parser("campaign", help="every method in the closed loop on the same episodes, "
                                        "with the error tolerance of the grasp; with "
                                        "--baseline, a regression gate")
    c.add_argument("--out", required=True, help="report folder (campaign.md, campaign.csv, "
                                                "campaign.json, tolerance.png, data/)")
    episodes = _default(run_campaign, "episodes")
    c.add_argument("--episodes", type=_positive_int, default=None,
                   help="episodes per method, half under set A's conditions, half under B's "
                        f"(default {episodes}; {GATE_EPISODES} with --gate)")
    c.add_argument("--tolerance-episodes", type=_positive_int, default=None, metavar="M",
                   help="episodes per tolerance level (default: min(episodes, 40))")
    seed = _default(run_campaign, "seed")
    c.add_argument("--seed", type=_seed, default=seed,
                   help=f"episode i plays env seed SEED + i (default {seed})")
    _workers_option(c)
    c.add_argument("--quick", action="store_true",
                   help="2 episodes per method, a few tolerance levels, 12 still frames a set")
    c.add_argument("--only", action="append", metavar="NAME", choices=CAMPAIGN_SOURCES,
                   help="play only this built-in method (" + ", ".join(CAMPAIGN_SOURCES)
                        + "); repeatable (default: every one)")
    c.add_argument("--method", action="append", metavar="PLUGIN",
                   type=_plugin_type("the campaign plays every method"),
                   help=f"also play and score {USER_FORMS} (a detector's NAME: a detector "
                        "or a function that makes one); repeatable")
    c.add_argument("--baseline", metavar="CAMPAIGN.json",
                   help="an earlier run's campaign.json: after the run, compare each method's "
                        "grasp success with its own there; exit status 1 when one fell by "
                        "more than 2 standard errors (docs/campaign-guide.md, 'The gate')")
    c.add_argument("--dynamics", choices=["fixed", "hanging"], default="fixed",
                   help="fixed: the arm's base welded to the world; hanging: the robot hangs "
                        "on the wire in the wind, drawn per episode (default fixed)")
    c.add_argument("--gate", action="store_true",
                   help=f"a gate-sized run: {GATE_EPISODES} episodes per method (unless "
                        "--episodes), enough to catch a fall of 5 points from a success rate "
                        "of 1.00; no still frames, no tolerance study (name the methods with "
                        "--only: the oracle and ahsl-plus take about 5 min on two cores)")
    _ray_option(c)
    _common(c)
    c.set_defaults(func=cmd_campaign)


def _add_demo(sub) -> None:
    m = sub.add_parser("demo", help="the main job on defaults (see the README)")
    out, frames, seed, episodes = (_default(demo.run, k) for k in ("out", "frames", "seed",
                                                                   "episodes"))
    m.add_argument("--out", default=out, help=f"report folder (default {out})")
    m.add_argument("--frames", type=_positive_int, default=frames,
                   help=f"frames per set (default {frames})")
    m.add_argument("--seed", type=_seed, default=seed, help=f"seed (default {seed})")
    m.add_argument("--episodes", type=_positive_int, default=episodes,
                   help=f"closed-loop grasp episodes with {DEFAULT_METHOD} in the loop "
                        f"(default {episodes})")
    _workers_option(m, min(2, os.cpu_count() or 1), ", or 1 on one core")
    _common(m)
    m.set_defaults(func=cmd_demo)


_SUBCOMMANDS = (_add_generate, _add_self_mask, _add_train, _add_evaluate, _add_detect,
                _add_world, _add_swing, _add_export, _add_bench, _add_reproduce, _add_grasp,
                _add_campaign, _add_demo)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="wiregrasp", description=_DESCRIPTION)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for add in _SUBCOMMANDS:
        add(sub)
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
