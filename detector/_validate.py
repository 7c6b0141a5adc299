"""Shared input checks for the detector: one place, messages that say what to do."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["DetectorError", "as_gray_uint8", "check_int", "check_choice", "read_npz"]


class DetectorError(ValueError):
    """Misuse of the detector: bad image, bad option or a bad model file."""


def read_npz(path: Path, bad: str) -> dict[str, np.ndarray]:
    """Every array of the .npz archive at ``path``, read without unpickling anything.

    Anything else raises :class:`DetectorError` starting with ``bad`` (e.g. "model file X is
    not a wiregrasp ahsl model") and saying what the file is instead: not an .npz archive at
    all, a bare .npy array, or a damaged archive (cut short, an unreadable member).
    """
    try:
        with open(path, "rb") as fh:
            magic = fh.read(4)
            fh.seek(0)
            if magic[:2] != b"PK":
                what = "a bare .npy array" if magic[:1] == b"\x93" else "not a file numpy saved"
                raise DetectorError(f"{bad} ({what}, not an .npz archive); retrain it")
            with np.load(fh, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
    except DetectorError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError, TypeError) as exc:
        raise DetectorError(f"{bad} or is damaged ({type(exc).__name__}: {exc}); retrain it") \
            from None


def check_model_method(z: dict, path: Path, method: str, fmt: str) -> None:
    """Raise :class:`DetectorError` when the archive ``z`` read from ``path`` is a wiregrasp
    model (metadata format ``fmt``) of another method than ``method``, naming it; anything
    else is left to the loader's own checks."""
    try:
        meta = json.loads(str(z["metadata"][()]))
    except (KeyError, ValueError, TypeError):
        return
    other = meta.get("method") if isinstance(meta, dict) and meta.get("format") == fmt else None
    if other is not None and other != method:
        raise DetectorError(f"model file {path} is for method {other!r}, not {method!r}: use "
                            f"it with --method {other}, or pass a model trained with --method "
                            f"{method}")


def check_choice(name: str, value: str, valid: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``valid``, else raise naming the valid options."""
    if value not in valid:
        raise DetectorError(f"{name}={value!r} is not supported; use one of {', '.join(valid)}")
    return value


def check_int(name: str, value, lo: int, hi: int | None = None) -> int:
    """Return ``value`` as int if it is an integer in [lo, hi], else raise."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise DetectorError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise DetectorError(f"{name} must be {rng}, got {value}")
    return value


_ACCEPTED = (
    "accepted: uint8 (0..255), or float32/float64 with values in [0, 1]; "
    "shape (H, W), (H, W, 1), (H, W, 3) RGB or (H, W, 4) RGBA"
)


def _conversion_hint(dt: np.dtype) -> str:
    """How to bring an image of an unsupported dtype to uint8."""
    if dt == np.uint16:
        return "a 16-bit image: scale it, (a // 257).astype(np.uint8)"
    return "convert values in 0..255 with np.clip(a, 0, 255).astype(np.uint8)"


def as_gray_uint8(image, *, name: str = "image", min_side: int = 1) -> np.ndarray:
    """Validate an image and return it as a C-contiguous (H, W) uint8 grey image.

    Colour (H, W, 3) RGB and (H, W, 4) RGBA images are converted to grey with OpenCV
    (``cv2.COLOR_RGB2GRAY``); float images in [0, 1] are scaled by 255 and rounded.
    Raises :class:`DetectorError` on anything else, naming ``name`` and the accepted forms.
    ``min_side`` is the smallest allowed height and width (e.g. the patch size).
    """
    import cv2

    if not isinstance(image, np.ndarray):
        raise DetectorError(
            f"{name} must be a numpy array, got {type(image).__name__}; {_ACCEPTED}"
        )
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (3, 4)):
        raise DetectorError(f"{name} has shape {image.shape}; {_ACCEPTED}")
    if image.size == 0:
        raise DetectorError(f"{name} is empty (shape {image.shape}); pass a non-empty image")
    dt = image.dtype
    if dt == np.uint8:
        img = image
    elif dt in (np.float32, np.float64):
        if not np.all(np.isfinite(image)):
            raise DetectorError(
                f"{name} contains NaN or infinite values; replace them (np.nan_to_num) first"
            )
        lo, hi = float(image.min()), float(image.max())
        if lo < 0.0 or hi > 1.0:
            raise DetectorError(
                f"{name} is a float image with values in [{lo:g}, {hi:g}]; float images must lie "
                "in [0, 1] (divide by 255, or convert to uint8)"
            )
        img = np.rint(image.astype(np.float64) * 255.0).astype(np.uint8)
    else:
        raise DetectorError(
            f"{name} has dtype {dt}, which is not supported; {_ACCEPTED} "
            f"({_conversion_hint(dt)})"
        )
    if img.ndim == 3:
        code = cv2.COLOR_RGB2GRAY if img.shape[2] == 3 else cv2.COLOR_RGBA2GRAY
        img = cv2.cvtColor(np.ascontiguousarray(img), code)
    check_min_side(img, min_side, name)
    return np.ascontiguousarray(img)


def check_min_side(image: np.ndarray, min_side: int, name: str = "image") -> None:
    """DetectorError unless ``image`` (H, W[, C]) is at least ``min_side`` pixels high and
    wide (one patch)."""
    h, w = image.shape[:2]
    if h < min_side or w < min_side:
        raise DetectorError(
            f"{name} is {h}x{w} pixels, smaller than the {min_side}x{min_side} minimum "
            "(one patch); pass a larger image or use a smaller patch size m"
        )
