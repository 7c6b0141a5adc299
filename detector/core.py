"""The AHSL detector: filter → patches → features → SVM → RANSAC line → (θ, λ).

A baseline detector is any object with ``detect(image) -> Detection`` (and a ``name``); the
metrics and the benchmark only use that interface.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import assets

from . import filter as _filter
from ._validate import DetectorError, as_gray_uint8, check_choice, check_int
from .band import centre_on_band
from .detection import Detection
from .features import n_features, patch_features
from .lbp import _lbp_codes
from .line import centre_edge_pair, fit_line, line_endpoints, theta_lambda_from_line
from .model import load_model_file, save_model_file
from .patches import box_centres_uv, grid_boxes, points_on_mask
from .robot import resolve_ignore
from .svm import RBFDecision

__all__ = [
    "Detection", "Params", "Detector", "PatchGrid", "load", "bundled_model_path",
    "detection_from_centres", "with_patches", "MIN_LINE_PATCHES",
]

#: The fewest patches a line of a model trained by this version must hold (and the fewest
#: positives a frame must have): four strides of a wire three patches wide, or twelve strides
#: (108 px) of a narrow one.
MIN_LINE_PATCHES = 12

#: The file name of each trained method's bundled model in ``assets/models``.
BUNDLED_MODELS = {"ahsl": "ahsl_default.npz", "ahsl-plus": "ahslplus_default.npz",
                  "hog-svm": "hogsvm_default.npz"}


def bundled_model_path(method: str = "ahsl") -> Path:
    """The model bundled with the package for a trained ``method`` (``assets/models``)."""
    check_choice("method", method, tuple(BUNDLED_MODELS))
    return assets.path(f"{assets.MODELS}/{BUNDLED_MODELS[method]}")


@dataclass(frozen=True)
class Params:
    """Every knob of the method; stored in the model file's metadata.

    ``min_positives`` / ``min_inliers``: a frame with fewer positive patches, or fewer RANSAC
    inliers, is "no wire"; ``min_share``: so is a frame whose line holds less than that share
    of the positive patches.  A model trained by this version keeps both counts at
    ``MIN_LINE_PATCHES`` and chooses the share on its training frames (:func:`detector.train`):
    a share does not hold a better classifier back, where counts chosen for one classifier's
    false positives turn away a short wire that a better one finds (older models: counts
    chosen by :func:`detector.choose_thresholds`, share 0).
    ``ransac_iterations`` None means eq. 17, adaptive: k = 11 for the paper's ε = 0.5, more
    when the consensus found holds a smaller share, up to ``detector.line.MAX_ITERATIONS``
    (400); a number fixes k (the paper used 15).
    ``band_centre``: RANSAC's line is placed on the wire's centre, between the band's edges
    and then between the wire's two silhouettes in the camera image
    (:func:`detector.band.centre_on_band`), as ``ahsl-plus``'s band step places its own; the
    inliers, and so the no-wire rule, are RANSAC's.  A model trained by this version has it
    on (older models: off, the line through the inliers as before).
    """

    filter: str = "adaptive"
    beta: float = 0.2
    m: int = 12
    P: int = 16
    R: float = 2.0
    C: float = 2.0
    gamma: float = 45.2
    scaler: str = "none"
    ransac_threshold_px: float = 9.0
    ransac_iterations: int | None = None
    min_positives: int = 4
    min_inliers: int = 4
    max_abs_theta_deg: float = 89.0
    class_weight_pos: float = 1.0  # the SVM's C for wire patches is C x this (class balance)
    centre_pairs: bool = False  # centre the line between two edge bands (line.centre_edge_pair)
    min_share: float = 0.0
    band_centre: bool = False  # the line placed on the wire's centre (band.centre_on_band)

    def __post_init__(self):
        check_choice("filter", self.filter, _filter.MODES)
        check_int("m", self.m, 4, 128)
        check_int("P", self.P, 1, 64)
        check_int("min_positives", self.min_positives, 2)
        check_int("min_inliers", self.min_inliers, 2)
        if not 0.0 <= float(self.min_share) <= 1.0:
            raise DetectorError(f"min_share must be in [0, 1], got {self.min_share}")
        if not 0.0 <= float(self.beta) <= 1.0:
            raise DetectorError(f"beta must be in [0, 1], got {self.beta}")
        if not float(self.R) > 0:
            raise DetectorError(f"R must be > 0, got {self.R}")

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def detection_from_centres(
    centres_uv,
    shape: tuple[int, int],
    *,
    n_patches: int,
    threshold_px: float,
    iterations: int | None,
    min_positives: int,
    min_inliers: int,
    min_share: float = 0.0,
    max_abs_theta_deg: float = 89.0,
    c: float = float("nan"),
    rng=None,
    centre_pairs: bool = False,
    ignore=None,
    image=None,
    patch_size: int = 12,
) -> Detection:
    """RANSAC line through the wire patches' centres → :class:`Detection`, AHSL's rule.

    Found when there are at least ``min_positives`` centres, the line holds at least
    ``min_inliers`` of them and at least the share ``min_share`` of them, and it is not
    (nearly) horizontal. ``rng`` seeds RANSAC (default 0).
    ``centre_pairs``: centre the line between the wire's two edge bands
    (:func:`detector.line.centre_edge_pair`). ``ignore``: an (H, W) bool mask of pixels to
    disregard (e.g. the robot's own gripper in view); centres on it are dropped.
    ``image``: the camera frame ((H, W) grey or (H, W, 3) colour); when given, RANSAC's line
    is placed on the wire's centre (:func:`detector.band.centre_on_band`; ``patch_size``: the
    side of the patches whose centres these are); the found rule is unchanged.
    """
    centres = np.asarray(centres_uv, dtype=np.float64).reshape(-1, 2)
    if ignore is not None and len(centres):
        centres = centres[~points_on_mask(ignore, centres, shape)]
    rng = np.random.default_rng(0 if rng is None else rng)
    fit = fit_line(centres, threshold_px=threshold_px, iterations=iterations, rng=rng)
    if centre_pairs and fit:
        fit = centre_edge_pair(centres, fit, threshold_px=threshold_px, iterations=iterations,
                               rng=rng)
    point, direction = (fit.point, fit.direction) if fit else (None, None)
    if image is not None and fit:
        point, direction, _ = centre_on_band(image, centres, fit.inliers, point, direction,
                                             ignore=ignore, m=patch_size)
    theta_lam = (
        theta_lambda_from_line(point, direction, shape, max_abs_theta_deg) if fit else None
    )
    n_in = fit.n_inliers if fit else 0
    common = dict(
        n_patches=int(n_patches),
        n_positives=len(centres),
        n_inliers=n_in,
        centres_uv=centres,
        inliers=fit.inliers if fit else np.zeros(len(centres), dtype=bool),
        c=c,
    )
    found = (theta_lam is not None and len(centres) >= min_positives and n_in >= min_inliers
             and n_in >= min_share * len(centres))
    if not found:
        return Detection(False, **common)
    return Detection(
        True,
        theta_deg=theta_lam[0],
        lambda_px=theta_lam[1],
        endpoints_uv=line_endpoints(point, direction, shape),
        **common,
    )


def with_patches(d: Detection, boxes, positive, m: int, shape, ignore) -> Detection:
    """``d`` with the grid decisions that led to it (Detection's patch fields)."""
    counted = (np.ones(len(boxes), bool) if ignore is None
               else ~points_on_mask(ignore, box_centres_uv(boxes, m), shape))
    return dataclasses.replace(d, patch_boxes=np.asarray(boxes), patch_positive=positive,
                               patch_counted=counted, patch_size=int(m))


class PatchGrid:
    """The grid face of a patch method (AHSL, HOG + SVM): a class with ``params.m`` and a line
    step ``_line_step(boxes, decisions, shape, *, rng, ignore, image)`` gets its grid and
    :meth:`detection_from_patch_labels`, the line step on given labels instead of its
    classifier's (with labels from the wire mask: the line step's ceiling, ``evaluate
    --oracle-patches``)."""

    @property
    def patch_size(self) -> int:
        """The side m (px) of the grid's patches."""
        return int(self.params.m)

    def grid_boxes(self, shape) -> np.ndarray:
        """(N, 2) top-left (row, col) of the grid patches of an image of ``shape``."""
        return grid_boxes(*shape[:2], self.params.m)

    def detection_from_patch_labels(self, image, positive, *, rng=None, ignore=None):
        """The line step on grid labels ``positive`` ((N,) bool in :meth:`grid_boxes` order)."""
        shape = np.asarray(image).shape[:2]
        boxes = self.grid_boxes(shape)
        positive = np.asarray(positive, dtype=bool).reshape(-1)
        if positive.shape != (len(boxes),):
            raise DetectorError(f"{positive.size} patch labels for a grid of {len(boxes)} "
                                "patches")
        return self._line_step(boxes, np.where(positive, 1.0, -1.0), shape, rng=rng,
                               ignore=resolve_ignore(ignore, shape), image=image)


class Detector(PatchGrid):
    """AHSL detector: a trained RBF decision plus the method's parameters."""

    name = "ahsl"

    def __init__(self, decision: RBFDecision, params: Params, training: dict | None = None):
        if decision.n_features != n_features(params.P):
            raise DetectorError(
                f"the SVM expects {decision.n_features} features but P={params.P} gives "
                f"{n_features(params.P)}"
            )
        self.decision = decision
        self.params = params
        self.training = dict(training or {})

    # -- stages ------------------------------------------------------------------------
    def prepare(self, image) -> tuple[np.ndarray, np.ndarray | None, float]:
        """(filtered uint8 image, its LBP codes or None if constant, c) of a raw image."""
        gray = as_gray_uint8(image, min_side=self.params.m)
        filt, c = _filter._homomorphic(gray, self.params.filter)
        if filt.min() == filt.max():
            return filt, None, c
        return filt, _lbp_codes(filt, self.params.P, float(self.params.R)), c

    def features(self, filt: np.ndarray, codes: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        p = self.params
        return patch_features(filt, codes, boxes, p.m, p.P, p.beta)

    def patch_decisions(self, image) -> tuple[np.ndarray, np.ndarray, tuple[int, int], float]:
        """(grid boxes (N, 2), SVM decisions (N,), image shape, c); constant image → all −inf."""
        filt, codes, c = self.prepare(image)
        boxes = grid_boxes(*filt.shape, self.params.m)
        if codes is None:
            return boxes, np.full(len(boxes), -np.inf), filt.shape, c
        return boxes, self.decision.decision(self.features(filt, codes, boxes)), filt.shape, c

    # -- the face ----------------------------------------------------------------------
    def detect(self, image, *, rng=None, ignore=None) -> Detection:
        """Detect the wire in an (H, W) or (H, W, 3) uint8 frame.

        ``rng`` seeds RANSAC (default: a fixed seed 0, so a frame always gives the same
        answer). ``ignore``: (H, W) bool, pixels whose patches are disregarded; None: the
        robot's own gripper (:func:`detector.robot.robot_mask`).
        """
        gray = as_gray_uint8(image, min_side=self.params.m)
        boxes, dec, shape, c = self.patch_decisions(gray)
        ignore = resolve_ignore(ignore, shape)
        return self.detection_from_decisions(boxes, dec, shape, c, rng=rng, ignore=ignore,
                                             image=gray)

    def detection_from_decisions(self, boxes, dec, shape, c=float("nan"), *, rng=None,
                                 ignore=None, image=None):
        """Positive patches → RANSAC line → Detection (the thresholds applied).  ``image``:
        the camera frame the decisions are of, for ``params.band_centre``: the line is placed
        on the wire's centre in its grey version (without it, the line is RANSAC's through
        its inliers)."""
        p = self.params
        if image is not None and p.band_centre:
            image = as_gray_uint8(image, min_side=p.m)
            if image.shape != tuple(shape[:2]):
                raise DetectorError(f"the image is {image.shape[1]} x {image.shape[0]} but the "
                                    f"decisions are of a {shape[1]} x {shape[0]} one")
        else:
            image = None
        d = detection_from_centres(
            box_centres_uv(boxes[dec > 0], p.m), shape, n_patches=len(boxes),
            threshold_px=p.ransac_threshold_px, iterations=p.ransac_iterations,
            min_positives=p.min_positives, min_inliers=p.min_inliers, min_share=p.min_share,
            max_abs_theta_deg=p.max_abs_theta_deg, c=c, rng=rng,
            centre_pairs=p.centre_pairs, ignore=ignore,
            image=image, patch_size=p.m,
        )
        return with_patches(d, boxes, dec > 0, p.m, shape, ignore)

    _line_step = detection_from_decisions

    # -- persistence -------------------------------------------------------------------
    def with_params(self, **changes) -> Detector:
        """A copy with some parameters changed (e.g. thresholds); the SVM is shared."""
        return Detector(self.decision, dataclasses.replace(self.params, **changes), self.training)

    def save(self, path) -> Path:
        """Write the model file (see :mod:`detector.model`) atomically; returns the path."""
        meta = {"method": "ahsl", "params": self.params.to_json(), "training": self.training}
        return save_model_file(path, self.decision.to_arrays(), meta)

    def to_sklearn(self):
        """An sklearn ``SVC`` equivalent to this model's decision (takes scaled features)."""
        return self.decision.to_sklearn(self.params.C, self.params.class_weight_pos)


def load(path=None) -> Detector:
    """Load a detector; ``None`` loads the bundled ``assets/models/ahsl_default.npz``."""
    if path is None:
        path = bundled_model_path("ahsl")
        if not path.is_file():
            raise DetectorError(
                f"the bundled model {path} is missing; reinstall wiregrasp, or build it with "
                "`make model` in a checkout, or pass a model path"
            )
    arrays, meta = load_model_file(path)
    try:
        raw = dict(meta["params"])
        params = Params(**{k: raw[k] for k in Params.__dataclass_fields__ if k in raw})
    except (TypeError, KeyError, ValueError) as exc:
        raise DetectorError(f"model file {path} has bad parameters ({exc}); retrain it") from None
    decision = RBFDecision.from_arrays(arrays, params.gamma)
    return Detector(decision, params, meta.get("training"))
