"""The paper's vision baselines (Table III), each behind AHSL's interface.

Every baseline has a ``name`` (docs/CONVENTIONS.md §4 method name) and
``detect(image, *, rng=None, ignore=None) -> detector.Detection`` (``ignore``: the pixels to
disregard; None: the robot's own gripper, :mod:`detector.robot`):

- :class:`HoughDetector` (``hough``): Canny edges, OpenCV's Hough transform, the two longest
  nearly parallel segments as the wire's borders (Cong and Wei 2011; Weibing et al. 2012).
- :class:`HogSvmDetector` (``hog-svm``): HOG of each grid patch, an RBF SVM, AHSL's RANSAC line
  step (Song et al. 2014); trained by :func:`train_hog_svm`, stored with
  :meth:`HogSvmDetector.save` and read by :func:`load_hog_svm`.
- :class:`LbpFcmDetector` (``lbp-fcm``): per-patch entropies, Canny edge density and LBP
  entropy, fuzzy c-means into wire and background, the line of the wire cluster (Wenming 2014).

:func:`make_baseline` builds one by its method name.
"""

from .._validate import DetectorError
from .hogsvm import HogSvmDetector, HogSvmParams, hog_features, load_hog_svm, train_hog_svm
from .hough import HoughDetector
from .lbpfcm import LbpFcmDetector, fuzzy_cmeans, texture_features

VISION_BASELINES = ("hough", "hog-svm", "lbp-fcm")

__all__ = [
    "VISION_BASELINES",
    "make_baseline",
    "HoughDetector",
    "HogSvmDetector",
    "HogSvmParams",
    "hog_features",
    "train_hog_svm",
    "load_hog_svm",
    "LbpFcmDetector",
    "fuzzy_cmeans",
    "texture_features",
]


def make_baseline(method: str, *, model=None, **params):
    """The baseline detector named ``method`` (docs/CONVENTIONS.md §4).

    ``hough`` and ``lbp-fcm`` take their keyword parameters (see their modules); ``hog-svm``
    is trained, so it needs ``model``, the path of a file written by
    :meth:`HogSvmDetector.save`.
    """
    if method == "hough":
        return HoughDetector(**params)
    if method == "lbp-fcm":
        return LbpFcmDetector(**params)
    if method == "hog-svm":
        if model is None or params:
            raise DetectorError(
                "hog-svm is trained: pass model=PATH of a model from `wiregrasp train --method "
                "hog-svm` (and no other parameters)"
            )
        return load_hog_svm(model)
    raise DetectorError(f"unknown baseline {method!r}; choose one of {', '.join(VISION_BASELINES)}")
