"""``wiregrasp evaluate`` and ``wiregrasp detect``: a method's accuracy on a data set, and its
answer on image files."""

from __future__ import annotations

from pathlib import Path

import cv2
from tqdm import tqdm

import detector
from sim.dataset import open_dataset

from .errors import UsageError
from .methods import frame_inputs, make_detector

__all__ = ["evaluate_dataset", "format_evaluation", "read_image", "detect_images"]


def evaluate_dataset(method: str, data: str | Path, model: str | None = None,
                     limit: int | None = None, progress: bool = True) -> dict:
    """Accuracy (docs/CONVENTIONS.md §1) of ``method`` on the first ``limit`` frames of data set
    ``data`` (all by default): the figures of :func:`detector.evaluate`, with the set."""
    ds = open_dataset(data)
    det = make_detector(method, model, ds)
    n = min(len(ds), limit) if limit else len(ds)
    frames = tqdm(frame_inputs(method, ds, n, masks=method != "rangefinder"), total=n,
                  desc=f"evaluate {method}", unit="frame", disable=not progress)
    res = detector.evaluate(det.detect, frames, method=method)
    res["data"] = str(data)
    res["set"] = ds.set
    return res


def format_evaluation(res: dict) -> str:
    """The figures of an evaluation as a few lines of text."""
    lines = [f"{res['method']}: accuracy {res['accuracy']:.3f} ({res['correct']}/{res['n']}), "
             f"{res['ms_per_frame']:.2f} ms/frame"]
    parts = [f"{k.replace('_', '-')} {res[k]['accuracy']:.3f} (n={res[k]['n']})"
             for k in ("wire", "no_wire") if isinstance(res.get(k), dict)]
    if parts:
        lines.append("  frames with a wire / without: " + ", ".join(parts))
    for key, title in (("width", "by wire width"), ("depth", "by depth"),
                       ("light", "by lighting"), ("obstacle", "by obstacle"), ("set", "by set")):
        groups = res.get("by", {}).get(key)
        if groups:
            lines.append(f"  {title}: " + ", ".join(
                f"{k} {v['accuracy']:.3f} (n={v['n']})" for k, v in groups.items()))
    lines.append(f"  misses {res['misses']}, wrong line {res['wrong_line']}, false alarms "
                 f"{res['false_alarms']}; over wire frames with a line: mean |dtheta| "
                 f"{res['mean_abs_dtheta_deg']:.2f} deg, mean |dlambda| "
                 f"{res['mean_abs_dlambda_px']:.2f} px")
    p = res.get("patches")
    if p:
        lines.append(f"  patches (grid patches at least half wire vs none; the robot's own "
                     f"disregarded): true-positive rate {p['true_positive_rate']:.3f}, "
                     f"false-positive rate {p['false_positive_rate']:.3f}, precision "
                     f"{p['precision']:.3f}; per frame {p['per_frame_true']:.1f} wire patches, "
                     f"{p['per_frame_false']:.1f} false ones")
    return "\n".join(lines)


def read_image(path: str | Path):
    """An image file as RGB (or grey) uint8; UsageError when it cannot be read."""
    p = Path(path)
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED) if p.is_file() else None
    if img is None:
        raise UsageError(f"cannot read image {path}: not a file or not an image OpenCV reads")
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB if img.shape[2] == 4 else cv2.COLOR_BGR2RGB)
    return img


def detect_images(method: str, model: str | None, paths: list[str]):
    """``{"image": path, "found", "theta_deg", "lambda_px"}`` for each image, in order (a
    generator: each answer comes as soon as it is known)."""
    det = make_detector(method, model)
    for path in paths:
        yield {"image": path, **det.detect(read_image(path)).as_dict()}
