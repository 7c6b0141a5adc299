"""Training samples from generated data sets, for every trainable method.

A sample is one frame: ``(image, pool boxes, pool labels, truth)``.  The pool is the frame's
randomly drawn patches (:func:`sim.dataset.training_patches`) plus the detector's own grid,
labelled by the frame's wire mask (+1 wire, -1 background, 0 ambiguous: left out); the
trainers draw their patches from it (and mine hard negatives from it when asked).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

import detector
from detector.baselines import train_hog_svm
from detector.robot import robot_mask
from detector.train import initial_subset
from sim.dataset import open_dataset, patch_labels, training_patches

from .errors import UsageError

__all__ = ["training_samples", "subsample", "train_method"]


def training_samples(datasets, m: int, per_image: int, rng: np.random.Generator,
                     frames_per_set: int | None = None, progress: bool = True) -> list[tuple]:
    total = sum(min(len(ds), frames_per_set or len(ds)) for ds in datasets)
    samples = []
    with tqdm(total=total, desc="patches", unit="frame", disable=not progress) as bar:
        for ds in datasets:
            indices = list(range(min(len(ds), frames_per_set or len(ds))))
            for img, mask, boxes, labels, row in training_patches(
                ds, m, rng, per_image=per_image, indices=indices
            ):
                grid = detector.grid_boxes(*mask.shape, m)
                pool = np.concatenate([boxes, grid])
                pool_labels = np.concatenate([labels, patch_labels(mask, grid, m)])
                truth = {k: row[k] for k in ("has_wire", "theta_deg", "lambda_px")}
                samples.append((img, pool, pool_labels, truth))
                bar.update(1)
    return samples


def subsample(samples: list[tuple], per_image: int, rng: np.random.Generator) -> list[tuple]:
    """Each sample's pool cut down to at most ``per_image`` patches (up to a third wire), as
    :func:`detector.train` draws its first fit."""
    out = []
    for img, boxes, labels, truth in samples:
        keep = initial_subset(labels, per_image, rng)
        out.append((img, boxes[keep], labels[keep], truth))
    return out


def train_method(method: str, data: list, *, seed: int = 0, patch_size: int = 12,
                 per_image: int = 24, frames_per_set: int | None = None, progress: bool = True,
                 **options):
    """Train ``method`` (``ahsl-plus``, ``ahsl`` or ``hog-svm``) on the data sets in the
    folders ``data``; returns (the detector, the number of frames used). ``options`` go to the
    method's trainer (for ahsl: beta, filter, P, R, C, gamma, grid_search, scaler,
    mining_rounds, mine_per_image; for hog-svm: C, gamma, grid_search; ahsl-plus has none:
    its classifiers and frame threshold are chosen on held-out folds of the training frames).
    Every method learns off the robot's own pixels (the self mask), as it detects."""
    rng = np.random.default_rng(seed)
    seen = {}
    for d in data:
        key = Path(d).resolve()
        if key in seen:
            raise UsageError(f"--data {d} is given twice (as {seen[key]} too): each set once")
        seen[key] = d
    sets = [open_dataset(d) for d in data]
    samples = training_samples(sets, patch_size, per_image, rng, frames_per_set,
                               progress=progress)
    if method == "ahsl-plus":
        ignore = robot_mask(samples[0][0].shape) if samples else None
        det = detector.train_plus(samples, ignore=ignore, rng=rng, progress=progress)
    elif method == "hog-svm":
        keep = {k: options[k] for k in ("C", "gamma", "grid_search") if k in options}
        det = train_hog_svm(subsample(samples, per_image, rng), m=patch_size, rng=rng, **keep)
    else:
        det = detector.train(samples, m=patch_size, per_image=per_image, rng=rng, **options)
    det.training["data"] = [Path(d).name for d in data]
    _check_useful(det, samples)
    return det, len(samples)


def _check_useful(det, samples) -> None:
    """Refuse a model no better on its own training frames than answering "no wire" on
    every frame: a default that fails silently is worse than an error."""
    acc = det.training.get("threshold_train_accuracy",
                           det.training.get("train_frame_accuracy_crossfit"))
    if acc is None or not samples:
        return
    none = sum(not int(t["has_wire"]) for *_, t in samples) / len(samples)
    if acc <= none:
        raise UsageError(
            f"the trained model scores {acc:.3f} on its own training frames, no better than "
            f"answering 'no wire' on every frame ({none:.3f}): "
            + ("train on more frames of both sets" if det.name == "ahsl-plus" else
               "the SVM's (C, gamma) do not suit these features; train with --grid-search "
               "(the default) or give --C and --gamma"))
