"""Every detection method of docs/CONVENTIONS.md §4 behind one face: ``detect(input) -> Detection``.

Vision methods take the camera image; ``rangefinder`` takes the gripper's range readings, which
a data set records with every frame.  :func:`frame_inputs` gives each method its input from a
data set, so ``evaluate`` and ``reproduce`` treat all methods alike.

A user's own detector comes in as a *plug-in*, ``FILE.py:NAME`` or ``MODULE:NAME`` wherever a
method name goes (:func:`load_plugin`): ``NAME`` is a detector (an object with
``detect(image)``) or a function that makes one (called with the ``--model`` path when one is
given).  Its answers are read as a :class:`detector.Detection`, or as anything with ``found``,
``theta_deg`` and ``lambda_px`` (attributes or keys), so ``evaluate``, ``detect`` and
``grasp`` treat it as they treat the bundled methods.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import math
import os
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

import detector
from conventions import IMAGE_HEIGHT, IMAGE_WIDTH, Intrinsics
from detector.baselines import make_baseline
from detector.rangefinder import RangefinderDetector, RangefinderGeometry
from sim.scene import camera_fovy_deg, rangefinder_geometry

__all__ = ["METHODS", "TRAINABLE", "PATCH_METHODS", "DEFAULT_METHOD", "MethodError",
           "make_detector", "frame_inputs", "range_readings", "make_loop_detector",
           "loop_rangefinder", "is_plugin", "load_plugin", "plugin_source", "PluginDetector",
           "PLUGIN_FORMS"]

METHODS = ("ahsl-plus", "ahsl", "hough", "hog-svm", "lbp-fcm", "rangefinder")
TRAINABLE = ("ahsl-plus", "ahsl", "hog-svm")
#: The methods that classify grid patches and fit a line through them (evaluate --oracle-patches).
PATCH_METHODS = ("ahsl-plus", "ahsl", "hog-svm")
#: The project's best detector: the default of detect, evaluate, train, grasp and the demo.
DEFAULT_METHOD = "ahsl-plus"
LOOP_MIN_PATCHES = 12
#: How a user's own detector is named where a method goes (see :func:`load_plugin`).
PLUGIN_FORMS = "FILE.py:NAME or MODULE:NAME"


class MethodError(ValueError):
    """An unknown method, or a method that cannot run on what it was given."""


def is_plugin(method: str) -> bool:
    """Whether ``method`` names a user's detector (``FILE.py:NAME`` or ``MODULE:NAME``)."""
    return ":" in method


def _check(method: str) -> str:
    if method not in METHODS and not is_plugin(method):
        raise MethodError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}, "
                          f"or give your own detector as {PLUGIN_FORMS}")
    return method


def make_detector(method: str, model: str | None = None, dataset=None):
    """The detector of ``method``; ``model`` for trained methods (None: the bundled one);
    ``dataset`` for the rangefinder (its manifest holds the beam geometry and intrinsics);
    a plug-in (:func:`load_plugin`) gets ``model`` when it is a function."""
    _check(method)
    if is_plugin(method):
        return load_plugin(method, model)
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
    Its line is the pair's mid-line, not placed on the silhouettes (``band_centre`` off): the
    loop's figures were measured so.
    """
    if _check(method) in ("ahsl", "hog-svm"):
        det = make_detector(method, model).with_params(
            centre_pairs=True, min_positives=LOOP_MIN_PATCHES, min_inliers=LOOP_MIN_PATCHES)
        if method == "ahsl":
            det = det.with_params(ransac_threshold_px=float(detector.stride(det.params.m)),
                                  min_share=0.0, band_centre=False)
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


# ----------------------------------------------------------------------------- plug-ins
class PluginDetector:
    """A user's detector (``impl``, with ``detect(image)``) behind the methods' face: its
    answers as :class:`detector.Detection`, anything else refused in words.  ``name`` is the
    plug-in as given; it pickles as its name and model, so a worker or a detector process
    loads it again (:func:`load_plugin`) rather than copying it."""

    def __init__(self, spec: str, model: str | None, impl):
        self.name = spec
        self.model = model
        self.impl = impl

    def __reduce__(self):
        return load_plugin, (self.name, self.model)

    def detect(self, image, **_options) -> detector.Detection:
        """``impl.detect(image)`` as a Detection; a plug-in's own options are its business
        (the robot's self mask is :func:`detector.robot.robot_mask` for one that wants it)."""
        return self._call("detect", image)

    #: What a plug-in offers for ``evaluate --oracle-patches`` (its line step on grid labels
    #: taken from the wire mask), as the bundled patch methods do.
    PATCH_HOOKS = ("patch_size", "grid_boxes", "detection_from_patch_labels")

    @property
    def is_patch_method(self) -> bool:
        return all(hasattr(self.impl, k) for k in self.PATCH_HOOKS)

    @property
    def patch_size(self) -> int:
        return int(self.impl.patch_size)

    def grid_boxes(self, shape) -> np.ndarray:
        return np.asarray(self.impl.grid_boxes(shape))

    def detection_from_patch_labels(self, image, positive, **_options) -> detector.Detection:
        return self._call("detection_from_patch_labels", image, positive)

    def _call(self, what: str, *args) -> detector.Detection:
        """``impl.<what>(*args)`` as a Detection; the user's code raising is said in one line,
        with where it came from."""
        try:
            d = getattr(self.impl, what)(*args)
        except Exception as exc:
            raise MethodError(f"plug-in {self.name}: {what} raised {type(exc).__name__}: "
                              f"{exc} (call it from Python for the traceback)") from None
        return self._as_detection(d)

    def _as_detection(self, d) -> detector.Detection:
        get = d.get if isinstance(d, Mapping) else (lambda k: getattr(d, k, None))
        found, theta, lam = get("found"), get("theta_deg"), get("lambda_px")
        if found is None or (found and (theta is None or lam is None)):
            raise MethodError(
                f"plug-in {self.name}: detect returned {type(d).__name__}; it must return a "
                "detector.Detection, or something with found, theta_deg and lambda_px")
        if not found:
            return d if isinstance(d, detector.Detection) else detector.Detection(False)
        try:
            theta, lam = float(theta), float(lam)
        except (TypeError, ValueError):
            theta = lam = math.nan
        if not (math.isfinite(theta) and math.isfinite(lam) and -90.0 < theta < 90.0):
            raise MethodError(f"plug-in {self.name}: detect found a line with theta_deg "
                              f"{get('theta_deg')!r} and lambda_px {get('lambda_px')!r}; a "
                              "line has a finite theta_deg in (-90, 90) and a finite lambda_px "
                              "(docs/CONVENTIONS.md §1)")
        # a Detection keeps its patch decisions and drawing (the gallery, the patch figures)
        return d if isinstance(d, detector.Detection) else detector.Detection(True, theta, lam)


def _import_target(target: str):
    """The module of a plug-in: a file ``*.py`` (loaded once per process) or a module name,
    importable from the working folder too (it goes first on ``sys.path``, as ``python -m``
    puts it; worker processes inherit the path)."""
    if not target.endswith(".py"):
        here = os.getcwd()
        if here not in sys.path and "" not in sys.path:
            sys.path.insert(0, here)
        return importlib.import_module(target)
    path = Path(target).resolve()
    if not path.is_file():
        raise MethodError(f"plug-in file {target} does not exist")
    name = "wiregrasp_plugin_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def plugin_source(spec: str) -> Path | None:
    """The file a plug-in's code comes from (None when it cannot be found)."""
    target = spec.rpartition(":")[0]
    if target.endswith(".py"):
        return Path(target).resolve()
    try:
        found = importlib.util.find_spec(target)
    except (ImportError, ValueError):
        return None
    return Path(found.origin) if found is not None and found.origin else None


def load_plugin(spec: str, model: str | None = None) -> PluginDetector:
    """The user's detector named ``spec`` (``FILE.py:NAME`` or ``MODULE:NAME``, a module in the
    working folder or on ``PYTHONPATH``).  ``NAME`` is a detector, or a function that makes
    one: called with ``model`` when it is given, else with no argument.  Every failure,
    the user's own code's included, is a :class:`MethodError` that says what to do."""
    target, _, attr = spec.rpartition(":")
    if not target or not attr.isidentifier():
        raise MethodError(f"plug-in {spec!r}: give your detector as {PLUGIN_FORMS}, NAME "
                          "being a detector or a function that makes one")
    try:
        module = _import_target(target)
    except MethodError:
        raise
    except Exception as exc:
        hint = (" (is it in the working folder or on PYTHONPATH?)"
                if isinstance(exc, ModuleNotFoundError) else "")
        raise MethodError(f"plug-in {spec}: importing {target} failed: "
                          f"{type(exc).__name__}: {exc}{hint}") from None
    if not hasattr(module, attr):
        raise MethodError(f"plug-in {spec}: {target} defines no {attr}")
    obj = getattr(module, attr)
    if callable(getattr(obj, "detect", None)):
        if model is not None:
            raise MethodError(f"plug-in {spec}: {attr} is a detector already; --model goes "
                              "to a function that makes one")
        return PluginDetector(spec, model, obj)
    if not callable(obj):
        raise MethodError(f"plug-in {spec}: {attr} is a {type(obj).__name__}, neither a "
                          "detector (an object with detect(image)) nor a function that makes "
                          "one")
    try:
        made = obj(model) if model is not None else obj()
    except Exception as exc:
        raise MethodError(f"plug-in {spec}: {attr}({'' if model is None else repr(model)}) "
                          f"raised {type(exc).__name__}: {exc}") from None
    if not callable(getattr(made, "detect", None)):
        raise MethodError(f"plug-in {spec}: {attr}() gave a {type(made).__name__}, which has "
                          "no detect(image)")
    return PluginDetector(spec, model, made)
