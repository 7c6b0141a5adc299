"""Labelled data sets on disk (docs/CONVENTIONS.md §3): writing, resuming, reading, training
patches.

Layout::

    DIR/manifest.json      generator version, set, seed, count, image size, intrinsics, config,
                           "complete": true only once every frame and labels.csv are written
    DIR/labels.csv         one row per frame, header first (written last, atomically)
    DIR/images/000000.png  8-bit RGB as the camera saw it
    DIR/masks/000000.png   8-bit, 255 on visible wire pixels
    DIR/.parts/000000.json a finished frame's label row, while the set is being generated

Every file is written to a temporary name and renamed into place, and a frame counts as done only
when its part file exists (it is written after its image and mask), so an interrupted run resumes
without losing or duplicating a frame.

A complete set grows (the same set and seed, a larger count): its rows go back into part files
before the manifest says the new count, so from then on it reads as an unfinished set of the new
count, resumed as any other, and ends as the set of that count generated in one go.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from conventions import atomic_write_bytes

__all__ = [
    "GENERATOR_VERSION",
    "WORLD_VERSION",
    "FRAMES_OF_WORLD",
    "LEADING_COLUMNS",
    "DatasetError",
    "Dataset",
    "open_dataset",
    "write_png",
    "read_labels_csv",
    "training_patches",
    "patch_labels",
]

GENERATOR_VERSION = "wiregrasp-sim/2"
#: The version of the simulated world (docs/CONVENTIONS.md §2): raised whenever a change of
#: the world changes frames or labels.  A manifest records it (``world_version``; a set written
#: before the world had a version is world 0), and so does the env's id.
WORLD_VERSION = 2
#: The world whose camera frames each world renders.  A world that changed only what no camera
#: sees renders its predecessor's frames pixel for pixel (world 2 mended the rangefinders'
#: beams), so a model trained on those frames is trained on this world's.
FRAMES_OF_WORLD = {0: 0, 1: 1, 2: 1}
LEADING_COLUMNS = (
    "index", "image", "mask", "set", "has_wire", "theta_deg", "lambda_px", "wire_width_px",
    "depth_m",
)


class DatasetError(ValueError):
    """A data set is missing, incomplete, corrupt or not the one asked for."""


def encode_png(image: np.ndarray, name: str = "image") -> bytes:
    """PNG bytes of an RGB (H, W, 3) or grey (H, W) uint8 image."""
    arr = image[..., ::-1] if image.ndim == 3 else image
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(arr), [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise DatasetError(f"could not encode {name} as PNG")
    return buf.tobytes()


def write_png(path: Path, image: np.ndarray) -> None:
    atomic_write_bytes(path, encode_png(image, path.name))


def write_labels_csv(path: Path, rows: list[dict]) -> None:
    columns = list(LEADING_COLUMNS)
    for r in rows:
        columns += [k for k in r if k not in columns]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    atomic_write_bytes(path, buf.getvalue().encode())


def read_labels_csv(path: Path) -> tuple[list[str], list[dict]]:
    """The header and the rows of a labels.csv, every value the text it was written as (so the
    rows, written again with :func:`write_labels_csv`, give the same bytes)."""
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


@dataclass
class Dataset:
    """A complete data set, read back: rows of labels and lazy images and masks."""

    root: Path
    manifest: dict
    rows: list[dict]

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def set(self) -> str:
        return str(self.manifest.get("set"))

    @property
    def world_version(self) -> int:
        """The world the set was rendered in (0: written before the world had a version)."""
        return int(self.manifest.get("world_version", 0))

    def _read(self, rel: str, colour: bool) -> np.ndarray:
        path = self.root / rel
        flag = cv2.IMREAD_COLOR if colour else cv2.IMREAD_GRAYSCALE
        img = cv2.imread(str(path), flag) if path.is_file() else None
        if img is None:
            raise DatasetError(f"{path} is missing or not a readable PNG; regenerate the set")
        size = self.manifest.get("image_size") or {}
        want = (size.get("height"), size.get("width"))
        if None not in want and img.shape[:2] != want:
            raise DatasetError(f"{path} is {img.shape[0]}x{img.shape[1]} pixels, not the "
                               f"set's {want[0]}x{want[1]} (manifest.json); regenerate the set")
        return img[..., ::-1].copy() if colour else img

    def _row(self, i) -> dict:
        n = len(self.rows)
        if isinstance(i, bool) or not isinstance(i, int | np.integer):
            raise TypeError(f"a frame index is an integer, not {type(i).__name__}")
        if not -n <= i < n:
            raise IndexError(f"no frame {i} in {self.root}: it holds {n} frames, 0 to {n - 1}")
        return self.rows[i]

    def image(self, i: int) -> np.ndarray:
        """Frame i as (H, W, 3) uint8 RGB (negative i counts from the end)."""
        return self._read(self._row(i)["image"], colour=True)

    def mask(self, i: int) -> np.ndarray:
        """The visible-wire mask of frame i, (H, W) uint8 in {0, 255}."""
        return self._read(self._row(i)["mask"], colour=False)

    def frames(self) -> Iterator[tuple[np.ndarray, dict]]:
        for i in range(len(self)):
            yield self.image(i), self.rows[i]


_FLOAT_COLUMNS = ("theta_deg", "lambda_px", "wire_width_px", "depth_m")


def open_dataset(path: str | Path) -> Dataset:
    """Read a complete data set (what ``wiregrasp generate`` writes).

    Parameters
    ----------
    path : str or path-like
        The data set's folder (``manifest.json``, ``labels.csv``, ``images/``, ``masks/``).

    Returns
    -------
    Dataset
        Its manifest, one row of labels a frame (``rows``), and ``image(i)`` / ``mask(i)``,
        read on demand: (240, 320, 3) RGB and (240, 320) uint8 (255 on the visible wire).

    Raises
    ------
    DatasetError
        The folder is missing, not a data set, unfinished or damaged; the message says what
        to do (generate it, finish it with the same command, regenerate it).

    Examples
    --------
    >>> import shutil, tempfile
    >>> from pathlib import Path
    >>> from sim.dataset import open_dataset
    >>> from sim.generate import generate
    >>> root = Path(tempfile.mkdtemp())
    >>> _ = generate("A", 2, 1, root / "A", progress=False)    # two labelled frames
    >>> ds = open_dataset(root / "A")
    >>> len(ds), ds.set, ds.image(0).shape, ds.mask(1).shape
    (2, 'A', (240, 320, 3), (240, 320))
    >>> list(ds.rows[0])[:7]        # labels.csv's leading columns, then every draw
    ['index', 'image', 'mask', 'set', 'has_wire', 'theta_deg', 'lambda_px']
    >>> open_dataset(root / "B")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    sim.dataset.DatasetError: data set ... does not exist; create it with 'wiregrasp generate'
    >>> shutil.rmtree(root)
    """
    root = Path(path)
    mpath = root / "manifest.json"
    if root.exists() and not root.is_dir():
        raise DatasetError(f"data set {root} is a file, not a data set's folder; give the "
                           "folder 'wiregrasp generate' wrote")
    if not root.is_dir():
        raise DatasetError(f"data set {root} does not exist; create it with 'wiregrasp generate'")
    try:
        manifest = json.loads(mpath.read_text())
    except FileNotFoundError:
        raise DatasetError(f"{root} has no manifest.json; it is not a wiregrasp data set") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise DatasetError(f"{mpath} is corrupt; regenerate the set") from None
    if not isinstance(manifest, dict) or "count" not in manifest:
        raise DatasetError(f"{mpath} is not a wiregrasp manifest; regenerate the set")
    if not manifest.get("complete"):
        raise DatasetError(
            f"data set {root} is incomplete; run the same 'wiregrasp generate' command to finish it"
        )
    try:
        header, rows = read_labels_csv(root / "labels.csv")
    except FileNotFoundError:
        raise DatasetError(f"{root} has no labels.csv; regenerate the set") from None
    if tuple(header[: len(LEADING_COLUMNS)]) != LEADING_COLUMNS:
        raise DatasetError(f"{root}/labels.csv does not start with {','.join(LEADING_COLUMNS)}")
    if len(rows) != int(manifest["count"]):
        raise DatasetError(
            f"{root}/labels.csv has {len(rows)} rows but the manifest says {manifest['count']}"
        )
    try:
        for r in rows:
            r["index"] = int(r["index"])
            r["has_wire"] = int(r["has_wire"])
            for k in _FLOAT_COLUMNS:
                r[k] = float(r[k])
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"{root}/labels.csv has a malformed row ({exc})") from None
    return Dataset(root, manifest, rows)


def patch_labels(mask: np.ndarray, boxes: np.ndarray, m: int,
                 pos_fraction: float = 0.5) -> np.ndarray:
    """Label of each m x m patch at top-left ``boxes`` (K, 2) (row, col) from a wire mask.

    +1: at least ``pos_fraction`` of the patch is wire and its centre pixel is wire;
    -1: no wire pixel within the patch grown by m/4 on each side; 0: ambiguous (left out).
    """
    wire = (mask > 127).astype(np.int32)
    ii = np.pad(wire.cumsum(0).cumsum(1), ((1, 0), (1, 0)))
    h, w = wire.shape

    def box_sum(r0, c0, r1, c1):
        r0, c0 = np.clip(r0, 0, h), np.clip(c0, 0, w)
        r1, c1 = np.clip(r1, 0, h), np.clip(c1, 0, w)
        return ii[r1, c1] - ii[r0, c1] - ii[r1, c0] + ii[r0, c0]

    r, c = boxes[:, 0], boxes[:, 1]
    inside = box_sum(r, c, r + m, c + m)
    g = m // 4
    near = box_sum(r - g, c - g, r + m + g, c + m + g)
    centre = wire[np.clip(r + m // 2, 0, h - 1), np.clip(c + m // 2, 0, w - 1)]
    out = np.zeros(len(boxes), dtype=np.int8)
    out[(inside >= pos_fraction * m * m) & (centre > 0)] = 1
    out[near == 0] = -1
    return out


def training_patches(
    ds: Dataset,
    m: int,
    rng: np.random.Generator,
    per_image: int = 60,
    indices: list[int] | None = None,
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]]:
    """Labelled training patches of a data set, image by image.

    Yields ``(image, mask, boxes (K, 2) top-left (row, col), labels (K,) in {+1, -1},
    label_row)``.
    Positives lie inside the wire mask, negatives in the background (see :func:`patch_labels`);
    up to ``per_image / 2`` of each are drawn at random positions (not only on the detector's
    grid), and about a quarter of the negatives lie just beside the wire (hard negatives).
    """
    half = per_image // 2
    for i in indices if indices is not None else range(len(ds)):
        img, mask = ds.image(i), ds.mask(i)
        h, w = mask.shape
        cand = np.stack([rng.integers(0, h - m + 1, 6 * per_image),
                         rng.integers(0, w - m + 1, 6 * per_image)], axis=1)
        ys, xs = np.nonzero(mask > 127)
        if len(ys):
            pick = rng.integers(0, len(ys), 4 * per_image)
            jitter = rng.integers(-m // 2, m // 2 + 1, size=(4 * per_image, 2))
            near = np.stack([ys[pick], xs[pick]], axis=1) - m // 2 + jitter
            # Hard negatives: the same points pushed sideways off the wire.
            off = rng.choice([-1, 1], size=(2 * per_image, 2)) * rng.integers(
                m, 3 * m, size=(2 * per_image, 2))
            hard = np.stack([ys[pick[: 2 * per_image]], xs[pick[: 2 * per_image]]], axis=1) + off
            cand = np.concatenate([near, hard, cand])
        cand[:, 0] = np.clip(cand[:, 0], 0, h - m)
        cand[:, 1] = np.clip(cand[:, 1], 0, w - m)
        lab = patch_labels(mask, cand, m)
        pos = cand[lab == 1][:half]
        neg_idx = rng.permutation(np.flatnonzero(lab == -1))
        neg = cand[neg_idx[: per_image - len(pos)]]
        boxes = np.concatenate([pos, neg]).astype(np.int32)
        labels = np.concatenate([np.ones(len(pos), np.int8), -np.ones(len(neg), np.int8)])
        yield img, mask, boxes, labels, ds.rows[i]
