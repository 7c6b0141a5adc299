"""Ground-wire detectors (pure vision on numpy arrays): the paper's AHSL, the project's
``ahsl-plus`` and the baselines.

>>> import detector
>>> det = detector.load_plus()       # ahsl-plus, the bundled model (or a path)
>>> det = detector.load()            # the paper's AHSL, bundled, or detector.load("model.npz")
>>> d = det.detect(image)            # (H, W) or (H, W, 3) uint8
>>> d.found, d.theta_deg, d.lambda_px
"""

from ._validate import DetectorError
from .baselines import (
    HogSvmDetector,
    HoughDetector,
    LbpFcmDetector,
    fuzzy_cmeans,
    hog_features,
    load_hog_svm,
    train_hog_svm,
)
from .bench import run_bench
from .core import Detection, Detector, Params, bundled_model_path, load
from .features import patch_features
from .filter import adaptive_c, homomorphic
from .lbp import lbp
from .line import fit_line, line_from_theta_lambda, ransac_iterations, theta_lambda_from_line
from .metrics import evaluate, is_correct
from .patches import grid_boxes, patch_count, stride
from .plus import AhslPlus, load_plus
from .plustrain import train_plus
from .robot import robot_mask
from .svm import RBFDecision, fit_svm
from .train import RANSAC_BAND_STRIDES, choose_thresholds, sample_boxes, train

__all__ = [
    "DetectorError",
    "Detection",
    "Detector",
    "AhslPlus",
    "load_plus",
    "train_plus",
    "Params",
    "load",
    "bundled_model_path",
    "lbp",
    "homomorphic",
    "adaptive_c",
    "grid_boxes",
    "patch_count",
    "stride",
    "patch_features",
    "RBFDecision",
    "fit_svm",
    "fit_line",
    "ransac_iterations",
    "theta_lambda_from_line",
    "line_from_theta_lambda",
    "train",
    "sample_boxes",
    "choose_thresholds",
    "RANSAC_BAND_STRIDES",
    "evaluate",
    "is_correct",
    "run_bench",
    "robot_mask",
    "HoughDetector",
    "HogSvmDetector",
    "LbpFcmDetector",
    "train_hog_svm",
    "load_hog_svm",
    "hog_features",
    "fuzzy_cmeans",
]
