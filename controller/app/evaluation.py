"""``wiregrasp evaluate`` and ``wiregrasp detect``: a method's accuracy on a data set, and its
answer on image files."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

import detector
from conventions import IMAGE_HEIGHT, IMAGE_WIDTH, theta_error_deg
from detector import method_names, resolve
from detector.metrics import oracle_patch_labels
from sim.contact import contact_sheet, draw_line, draw_text
from sim.dataset import FRAMES_OF_WORLD, open_dataset

from .errors import UsageError
from .methods import frame_inputs, make_detector

__all__ = ["evaluate_dataset", "format_evaluation", "headline", "read_image", "detect_images",
           "worst_frames", "gallery", "model_world"]

GALLERY_FRAMES = 24  # the worst frames a gallery shows (4 columns)
_OUTCOME_RANK = {"false alarm": 0, "miss": 1, "wrong line": 2, "correct": 3}


def evaluate_dataset(method: str, data: str | Path, model: str | None = None,
                     limit: int | None = None, progress: bool = True,
                     gallery_png: str | Path | None = None, oracle_patches: bool = False
                     ) -> dict:
    """Accuracy (docs/CONVENTIONS.md §1) of ``method`` on the first ``limit`` frames of data set
    ``data`` (all by default): the figures of :func:`detector.evaluate`, with the set; and,
    with ``gallery_png``, the worst frames drawn into that PNG (:func:`gallery`).

    ``oracle_patches`` (patch methods only): the method's classifier is replaced by a perfect
    one, its grid patches labelled from the wire mask (wire when at least half the patch's
    pixels are wire), and those labels go through the method's own line step and frame
    decision: the accuracy is the line step's ceiling.
    """
    record = resolve(method)
    if oracle_patches and not record.plugin and not record.patch_grid:
        raise UsageError(f"--oracle-patches replaces a patch classifier by the mask's labels: "
                         f"use it with {', '.join(method_names(patch_grid=True))}, not {method}")
    ds = open_dataset(data)
    det = make_detector(method, model, ds)
    if oracle_patches and not record.has_ceiling(det):
        raise UsageError(f"--oracle-patches replaces a patch classifier by the mask's labels: "
                         f"plug-in {method} has no {', '.join(det.PATCH_HOOKS)} (a patch "
                         "method's grid, and its line step on given grid labels)")
    n = min(len(ds), limit) if limit else len(ds)
    frames = tqdm(frame_inputs(method, ds, n, masks=True), total=n,
                  desc=f"evaluate {method}" + (" (oracle patches)" if oracle_patches else ""),
                  unit="frame", disable=not progress)
    if oracle_patches:
        frames = (((image, mask), row, mask) for image, row, mask in frames)
        res = detector.evaluate(lambda x: oracle_line_step(det, *x), frames, method=method)
        res["oracle_patches"] = True
    else:
        res = detector.evaluate(det.detect, frames, method=method)
    res["data"] = str(data)
    res["set"] = ds.set
    res["world_version"] = ds.world_version
    trained = model_world(det)
    if trained is not None and not same_frames(trained, ds.world_version):
        res["note"] = (f"the model was trained on frames of world {trained}; this set is of "
                       f"world {ds.world_version}")
    if gallery_png is not None:
        if record.reads != "image":
            raise UsageError("--gallery draws camera frames: use it with a vision method")
        detect = ((lambda image, k: oracle_line_step(det, image, ds.mask(k))) if oracle_patches
                  else (lambda image, k: det.detect(image)))
        drawn = gallery(detect, ds, res["frames"], gallery_png)
        res["gallery"] = None if drawn is None else str(drawn)
    return res


def model_world(det) -> int | list | None:
    """The world the model of a trained detector was trained on (a model trained before the
    world had a version: 0), or None for a method without a model."""
    training = getattr(det, "training", None)
    if not isinstance(training, dict) or not training:
        return None
    return training.get("world_version", 0)


def same_frames(trained: int | list, world: int) -> bool:
    """Whether a model trained in world(s) ``trained`` saw the camera frames of ``world``."""
    frames = FRAMES_OF_WORLD.get
    worlds = trained if isinstance(trained, list) else [trained]
    return all(frames(w, w) == frames(world, world) for w in worlds)


def oracle_line_step(det, image, mask):
    """``det``'s line step and frame decision on its grid labelled from the wire ``mask``."""
    boxes = det.grid_boxes(np.asarray(image).shape)
    return det.detection_from_patch_labels(image, oracle_patch_labels(mask, boxes,
                                                                       det.patch_size))


def worst_frames(records: list[dict], count: int = GALLERY_FRAMES) -> list[dict]:
    """The ``count`` worst of an evaluation's per-frame records that are wrong: false alarms,
    then misses, then wrong lines by their error (λ px + 5 x θ deg); a correct frame is
    never among them."""
    def badness(r: dict) -> tuple:
        err = r.get("dlambda_px", 0.0) + 5.0 * r.get("dtheta_deg", 0.0)
        return _OUTCOME_RANK[r["outcome"]], -err
    wrong = [r for r in records if r["outcome"] != "correct"]
    return sorted(wrong, key=badness)[:count]


def _tile(image: np.ndarray, row: dict, d, rec: dict) -> np.ndarray:
    img = np.ascontiguousarray(image.copy())
    for (u, v), inl in zip(np.rint(d.centres_uv).astype(int), d.inliers, strict=False):
        cv2.circle(img, (int(u), int(v)), 2, (0, 230, 255) if inl else (255, 200, 0), -1)
    if int(row["has_wire"]):
        draw_line(img, float(row["theta_deg"]), float(row["lambda_px"]), (0, 255, 0))
    if d.found:
        draw_line(img, d.theta_deg, d.lambda_px, (255, 0, 255))
    if int(row["has_wire"]) and d.found:
        dt = theta_error_deg(d.theta_deg, row["theta_deg"])
        text = (f"{rec['outcome']}: d_th {dt:.1f} "
                f"d_la {abs(d.lambda_px - float(row['lambda_px'])):.0f}")
    else:
        text = rec["outcome"]
    if rec.get("halves") == "one half hidden":
        text += " (half hidden)"
    text = f"#{row['index']} {row.get('set', '')} {text}"
    draw_text(img, text, (4, img.shape[0] - 6))
    return img


def gallery(detect, ds, records: list[dict], path: str | Path,
            count: int = GALLERY_FRAMES) -> Path | None:
    """The worst wrong frames of an evaluation in a grid PNG at ``path``: each with the true
    line (green), the detected line (magenta), the positive patches (orange dots; cyan: the
    line's inliers) and why it is wrong (miss, wrong line, false alarm) with its errors,
    marked "half hidden" where one half of the wire is hidden along its visible run;
    ``detect(image, k)`` answers frame ``k`` of ``ds`` as the evaluation did.  None (and no
    file) when no frame is wrong."""
    worst = worst_frames(records, count)
    if not worst:
        return None
    by_index = {int(r["index"]): k for k, r in enumerate(ds.rows)}
    tiles = []
    for rec in worst:
        k = by_index[int(rec["index"])]
        image = ds.image(k)
        tiles.append(_tile(image, ds.rows[k], detect(image, k), rec))
    return contact_sheet(tiles, path, columns=4)


def _share(group: dict) -> str:
    """A group's accuracy to three places, or "-" for a group without frames."""
    return f"{group['accuracy']:.3f}" if group["n"] else "-"


def headline(res: dict) -> str:
    """An evaluation's score as the contract puts it (docs/CONVENTIONS.md §1): the accuracy on
    the determinable frames first, then over all frames, then on the half-hidden frames; the
    accuracy over all frames alone when there is no split (no masks)."""
    if "determinable" not in res:
        return f"accuracy {res['accuracy']:.3f} ({res['correct']}/{res['n']})"
    d, h = res["determinable"], res["half_hidden"]
    return (f"accuracy {_share(d)} on determinable frames ({d['correct']}/{d['n']}); "
            f"{res['accuracy']:.3f} on all frames ({res['correct']}/{res['n']}); "
            f"{_share(h)} on half-hidden frames ({h['correct']}/{h['n']})")


def format_evaluation(res: dict) -> str:
    """The figures of an evaluation as a few lines of text."""
    what = " line step on oracle patches (its ceiling)" if res.get("oracle_patches") else ""
    sep = "; " if "determinable" in res else ", "
    lines = [f"{res['method']}{what}: {headline(res)}{sep}{res['ms_per_frame']:.2f} ms/frame"]
    parts = [f"{k.replace('_', '-')} {_share(res[k])} (n={res[k]['n']})"
             for k in ("wire", "no_wire") if isinstance(res.get(k), dict)]
    if parts:
        lines.append("  frames with a wire / without: " + ", ".join(parts))
    for key, title in (("width", "by wire width"), ("depth", "by depth"),
                       ("light", "by lighting"), ("obstacle", "by obstacle"),
                       ("clutter", "by clutter"), ("weather", "by weather"),
                       ("exposure", "by exposure"), ("blur", "by motion blur"),
                       ("defocus", "by defocus"), ("set", "by set"),
                       ("halves", "by the wire's halves in view"),
                       ("middle", "by where the visible wire's middle is")):
        groups = res.get("by", {}).get(key)
        if groups:
            lines.append(f"  {title}: " + ", ".join(
                f"{k} {_share(v)} (n={v['n']})" for k, v in groups.items()))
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
    """An image file as RGB (or grey) uint8; UsageError when it cannot be read.

    A 16-bit file (PNG or TIFF, full range 0..65535 by the formats' definition, as camera
    drivers save raw frames) is scaled to 8 bits, value // 257 rounded: an 8-bit image saved
    as 16 bits reads back as itself."""
    p = Path(path)
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED) if p.is_file() else None
    if img is None:
        raise UsageError(f"cannot read image {path}: not a file or not an image OpenCV reads")
    if img.dtype == np.uint16:
        img = ((img.astype(np.uint32) + 128) // 257).astype(np.uint8)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB if img.shape[2] == 4 else cv2.COLOR_BGR2RGB)
    return img


def detect_images(method: str, model: str | None, paths: list[str]):
    """``{"image": path, "found", "theta_deg", "lambda_px"}`` for each image, in order (a
    generator: each answer comes as soon as it is known).  A frame of another size than the
    hand-eye camera's is refused: the detectors, their patch size and the robot's self mask
    are the camera's."""
    det = make_detector(method, model)
    for path in paths:
        image = read_image(path)
        h, w = image.shape[:2]
        if (w, h) != (IMAGE_WIDTH, IMAGE_HEIGHT):
            raise UsageError(f"image {path} is {w} x {h}; the hand-eye camera's frames are "
                             f"{IMAGE_WIDTH} x {IMAGE_HEIGHT} (docs/CONVENTIONS.md §1): resize "
                             f"it to {IMAGE_WIDTH} x {IMAGE_HEIGHT} first (its lambda is then in "
                             "the resized frame's pixels)")
        yield {"image": path, **det.detect(image).as_dict()}
