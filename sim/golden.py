"""Golden frames: a few frames of fixed seeds, rendered once and kept in ``assets/golden``, that
the renderer's output is compared with (``tests/sim/test_golden.py``), so that no change to the
world goes unnoticed.  A change of the world renews them on purpose (``make golden``), in a
commit that says why.

A frame matches its golden image when their mean absolute difference is at most
``MEAN_TOLERANCE`` grey levels and at most ``FAR_SHARE`` of the pixels differ by more than
``FAR_LEVELS`` (OpenGL rasterisers on other machines may move an edge by a pixel or round a
shade otherwise), and the wire masks agree on all but ``MASK_SHARE`` of the pixels.  Each
frame's drawn parameters (``FrameConfig.row()``) and labels are kept too
(``golden.json``) and must come out the same (numbers within ``RECORD_RTOL``): a change of a
draw is seen even where it changes few pixels.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import assets

from .config import frame_rng
from .dataset import WORLD_VERSION
from .frames import Frame, FrameMaker
from .hanging import draw_still_motion

__all__ = ["GOLDEN_FRAMES", "GoldenFrame", "render_golden", "golden_dir", "compare",
           "record_differences", "MEAN_TOLERANCE", "FAR_LEVELS", "FAR_SHARE", "MASK_SHARE",
           "RECORD_RTOL"]

#: (set, seed, frame index, motion) of each golden frame: each shows the wire, one an obstacle,
#: one an instant of the hanging robot (its wire vibrating, ``generate --motion hanging``).
GOLDEN_FRAMES = (("A", 31, 0, "still"), ("A", 31, 5, "still"), ("B", 32, 2, "still"),
                 ("B", 32, 7, "still"), ("B", 32, 9, "hanging"))
MEAN_TOLERANCE = 1.0
FAR_LEVELS = 24
FAR_SHARE = 0.002
MASK_SHARE = 0.001
RECORD_RTOL = 1e-6  # the kept parameters and labels: numbers this close, all else equal


@dataclass(frozen=True)
class GoldenFrame:
    name: str
    set: str
    seed: int
    index: int
    motion: str = "still"


def golden_specs() -> list[GoldenFrame]:
    """The golden frames, each with the file name it is kept under."""
    return [GoldenFrame(f"{s}_{seed}_{i:03d}" + ("" if mo == "still" else f"_{mo}"), s, seed, i,
                        mo) for s, seed, i, mo in GOLDEN_FRAMES]


def golden_dir() -> Path:
    """Where the golden frames are kept (``assets/golden``)."""
    return assets.path("golden")


def _plain(value):
    """``value`` as JSON keeps it (numpy numbers and arrays as Python ones)."""
    return json.loads(json.dumps(value, default=lambda v: v.tolist() if hasattr(v, "tolist")
                                 else str(v)))


def render_golden(maker: FrameMaker | None = None
                  ) -> list[tuple[GoldenFrame, Frame, dict]]:
    """Every golden frame as this code renders it: (spec, frame, record), the record its
    drawn parameters (``config``) and its ``labels`` as ``golden.json`` keeps them."""
    own = maker is None
    maker = maker or FrameMaker()
    try:
        out = []
        for g in golden_specs():
            rng = frame_rng(g.seed, g.set, g.index)
            cfg = maker.sample(rng, g.set)
            if g.motion == "hanging" and maker.opts.motion == "still":
                draw_still_motion(rng, cfg)
            frame = maker.make(cfg)
            out.append((g, frame, _plain({"config": cfg.row(), "labels": frame.labels})))
        return out
    finally:
        if own:
            maker.close()


def record_differences(kept: dict, got: dict, path: str = "") -> list[str]:
    """Where a frame's record differs from its kept one: the keys (``config.x``) whose values
    differ (numbers beyond ``RECORD_RTOL``), are missing, or are new."""
    if isinstance(kept, dict) and isinstance(got, dict):
        out = []
        for k in sorted(set(kept) | set(got)):
            key = f"{path}.{k}" if path else str(k)
            if k not in kept or k not in got:
                out.append(f"{key} ({'new' if k not in kept else 'gone'})")
            else:
                out += record_differences(kept[k], got[k], key)
        return out
    if isinstance(kept, list) and isinstance(got, list) and len(kept) == len(got):
        return [d for i, (a, b) in enumerate(zip(kept, got, strict=True))
                for d in record_differences(a, b, f"{path}[{i}]")]
    numbers = (int, float)
    if (isinstance(kept, numbers) and isinstance(got, numbers)
            and not isinstance(kept, bool) and not isinstance(got, bool)):
        same = bool(np.isclose(kept, got, rtol=RECORD_RTOL, atol=1e-9, equal_nan=True))
    else:
        same = kept == got
    return [] if same else [f"{path} ({kept!r} -> {got!r})"]


def compare(image: np.ndarray, mask: np.ndarray, golden_image: np.ndarray,
            golden_mask: np.ndarray) -> dict:
    """How a frame differs from its golden one: mean absolute difference (grey levels), the
    share of pixels more than ``FAR_LEVELS`` apart, the share of mask pixels that differ, and
    ``ok`` (all within the tolerances of the module docstring)."""
    if image.shape != golden_image.shape or mask.shape != golden_mask.shape:
        return {"ok": False, "shape": [list(image.shape), list(golden_image.shape)]}
    diff = np.abs(image.astype(np.int16) - golden_image.astype(np.int16))
    mean = float(diff.mean())
    far = float((diff.max(axis=-1) > FAR_LEVELS).mean())
    masks = float(((mask > 0) != (golden_mask > 0)).mean())
    return {"ok": mean <= MEAN_TOLERANCE and far <= FAR_SHARE and masks <= MASK_SHARE,
            "mean_abs_diff": mean, "far_share": far, "mask_share": masks}


def manifest(records: list[dict] | None = None) -> dict:
    """What the golden frames were rendered with (kept beside them): the world, each frame's
    spec with its ``records`` entry (:func:`render_golden`), the tolerances."""
    records = records or [{} for _ in golden_specs()]
    return {"world_version": WORLD_VERSION,
            "frames": [{"name": g.name, "set": g.set, "seed": g.seed, "index": g.index, **r}
                       for g, r in zip(golden_specs(), records, strict=True)],
            "tolerance": {"mean_abs_diff": MEAN_TOLERANCE, "far_levels": FAR_LEVELS,
                          "far_share": FAR_SHARE, "mask_share": MASK_SHARE,
                          "record_rtol": RECORD_RTOL}}


def read_manifest() -> dict:
    """The manifest kept beside the golden frames ({} when there is none)."""
    path = golden_dir() / "golden.json"
    return json.loads(path.read_text()) if path.is_file() else {}
