"""Every detection method of docs/CONVENTIONS.md §4 behind one face: ``detect(input) -> Detection``.

Vision methods take the camera image; ``rangefinder`` takes the gripper's range readings, which
a data set records with every frame.  :func:`frame_inputs` gives each method its input from a
data set, so ``evaluate`` and ``reproduce`` treat all methods alike.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

import detector
from conventions import IMAGE_HEIGHT, IMAGE_WIDTH, Intrinsics
from detector.baselines import make_baseline
from detector.rangefinder import RangefinderDetector, RangefinderGeometry
from sim.scene import camera_fovy_deg, rangefinder_geometry

__all__ = ["METHODS", "TRAINABLE", "PATCH_METHODS", "DEFAULT_METHOD", "MethodError",
           "make_detector", "frame_inputs", "range_readings", "make_loop_detector",
           "loop_rangefinder"]

METHODS = ("ahsl-plus", "ahsl", "hough", "hog-svm", "lbp-fcm", "rangefinder")
TRAINABLE = ("ahsl-plus", "ahsl", "hog-svm")
#: The methods that classify grid patches and fit a line through them (evaluate --oracle-patches).
PATCH_METHODS = ("ahsl-plus", "ahsl", "hog-svm")
#: The project's best detector: the default of detect, evaluate, train, grasp and the demo.
DEFAULT_METHOD = "ahsl-plus"
LOOP_MIN_PATCHES = 12


class MethodError(ValueError):
    """An unknown method, or a method that cannot run on what it was given."""


def _check(method: str) -> str:
    if method not in METHODS:
        raise MethodError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    return method


def make_detector(method: str, model: str | None = None, dataset=None):
    """The detector of ``method``; ``model`` for trained methods (None: the bundled one);
    ``dataset`` for the rangefinder (its manifest holds the beam geometry and intrinsics)."""
    _check(method)
    if method == "ahsl":
        return detector.load(model)
    if method == "ahsl-plus":
        return detector.load_plus(model)
    if method == "rangefinder":
        if dataset is None:
            raise MethodError("the rangefinder baseline reads range sensors, not images: use it "
                              "with 'evaluate --data DIR' (or in the closed loop)")
        cfg = dataset.manifest.get("config", {})
        geom = cfg.get("rangefinders")
        intr = dataset.manifest.get("camera_intrinsics")
        if not geom or not intr:
            raise MethodError(f"data set {dataset.root} records no rangefinder readings; "
                              "regenerate it with this version of 'wiregrasp generate'")
        return RangefinderDetector(RangefinderGeometry.from_manifest(geom), f=intr["fx"],
                                   width=intr["width"], height=intr["height"])
    if method == "hog-svm":
        path = model if model is not None else detector.bundled_model_path(method)
        return make_baseline(method, model=path)
    return make_baseline(method)


def make_loop_detector(method: str, model: str | None = None):
    """The detector of ``method`` for the closed loop: as :func:`make_detector`, and for the
    rangefinder the robot model's beams and the camera's intrinsics (no data set needed).

    ``ahsl-plus`` runs as on still frames (its band line step centres the line between the
    wire's edges and its frame decision was chosen on held-out frames). The paper's patch
    methods (ahsl, hog-svm) fit their line the loop's way: centred between the two
    edge bands a near wire gives (``centre_pairs``), and at least ``LOOP_MIN_PATCHES`` patches
    (a model's still-frame counts, chosen to keep false alarms off frames without a wire, would
    drop most of a near wire's frames; in the loop the tracker's gate rejects a stray line).
    AHSL's inlier band is one stride of its grid there, and the counts alone are its no-wire
    rule (no share): the pairing was built for that band, and the wider band its training
    chooses for the still frames' wires (12 to 37 px wide) does not suit a near wire 60 px and
    wider (with it, 1 of 10 episodes that AHSL failed grasped, against 7 with one stride).
    """
    if _check(method) in ("ahsl", "hog-svm"):
        det = make_detector(method, model).with_params(
            centre_pairs=True, min_positives=LOOP_MIN_PATCHES, min_inliers=LOOP_MIN_PATCHES)
        if method == "ahsl":
            det = det.with_params(ransac_threshold_px=float(detector.stride(det.params.m)),
                                  min_share=0.0)
        return det
    if method != "rangefinder":
        return make_detector(method, model)
    return loop_rangefinder()


def loop_rangefinder() -> RangefinderDetector:
    """The rangefinder baseline with the robot model's beams and the camera's intrinsics."""
    intr = Intrinsics(IMAGE_WIDTH, IMAGE_HEIGHT, camera_fovy_deg())
    return RangefinderDetector(RangefinderGeometry.from_manifest(rangefinder_geometry()),
                               f=intr.f, width=intr.width, height=intr.height)


def range_readings(row: dict, names: list[str]) -> np.ndarray:
    """The readings of one labels.csv row in the order of the manifest's beam ``names``."""
    try:
        fan = [float(x) for x in str(row["range_fan_m"]).split(";")]
        central = float(row["range_m"])
    except (KeyError, ValueError):
        raise MethodError("labels.csv has no valid range_m / range_fan_m columns; regenerate "
                          "the data set") from None
    fan_names = sorted(n for n in names if n != "range")
    by_name = dict(zip(fan_names, fan, strict=False))
    by_name["range"] = central
    if len(by_name) != len(names):
        raise MethodError("labels.csv range readings do not match the manifest's beams")
    return np.array([by_name[n] for n in names])


def frame_inputs(method: str, ds, n: int | None = None, *, masks: bool = False
                 ) -> Iterator[tuple]:
    """(input, label row) for the first ``n`` frames of data set ``ds``, or (input, label row,
    wire mask) with ``masks`` (for the patch-level figures)."""
    _check(method)
    count = len(ds) if n is None else min(n, len(ds))
    names = list(ds.manifest["config"]["rangefinders"]["names"]) if method == "rangefinder" \
        else None
    for i in range(count):
        row = ds.rows[i]
        data = range_readings(row, names) if names is not None else ds.image(i)
        yield (data, row, ds.mask(i)) if masks else (data, row)
