"""A user's ONNX wire-segmentation model as a method: ``onnx:PATH`` wherever a method name goes
(:func:`load_onnx`; docs/CONVENTIONS.md §4).

The contract (:data:`CONTRACT`): one input, float32 N × 3 × H × W RGB in [0, 1] at the
camera's size (H = 240, W = 320; N symbolic or 1); its first output N × 1 × h × w wire
probability at the input size or an integer stride k of it (H / h = W / w = k).  When the
output's name contains "logit", or the model's metadata says ``output: logits``, its values
are logits and go through a sigmoid.  A file that is not such a model is refused when it is
loaded, in one line (:class:`~detector.validate.MethodError`), before any frame is read.

From the wire map to the line, the project's band line step (:mod:`detector.lines.band`), as
``ahsl-plus`` uses it without its frame-level model: each value of the map stands for its
k × k block of input pixels; a grid patch's score (12 × 12 patches at stride 9,
:mod:`detector.patches`) is the map's mean over it; the patches scoring above
:data:`PATCH_THRESHOLD` whose centres are off the robot's self mask are the positives, their
scores the weights; the best band hypothesis (:func:`~detector.lines.band.band_hypotheses`)
is the wire when the band step's own no-wire rule (:func:`~detector.lines.band.band_rule`)
says so (:func:`~detector.lines.band.detection_from_band`).  The Detection carries the grid
decisions (:func:`~detector.patches.with_patches`), so the patch figures, the breakdowns and
``evaluate --oracle-patches`` (the line step on the mask's grid labels) work as for the
bundled patch methods.

The model runs in ``onnxruntime`` on the CPU with one thread, in one session per detector,
opened when the detector is made (``onnxruntime`` is imported then: ``import detector``
stays light).  A detector pickles as its path: a worker process opens the model again.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from conventions import IMAGE_HEIGHT, IMAGE_WIDTH

from .detection import Detection
from .lines.band import BandParams, detection_from_band
from .patches import PATCH_SIDE, box_centres_uv, grid_boxes, points_on_mask, with_patches
from .robot import resolve_ignore
from .validate import DetectorError, MethodError, as_gray_uint8, check_min_side

__all__ = ["ONNX_PREFIX", "ONNX_FORM", "CONTRACT", "PATCH_THRESHOLD", "is_onnx", "onnx_path",
           "OnnxDetector", "OnnxFace", "load_onnx"]

#: The prefix that names an ONNX model where a method goes.
ONNX_PREFIX = "onnx:"
#: How an ONNX model is named where a method goes.
ONNX_FORM = "onnx:PATH.onnx"
#: What a model must be, as the refusals say it.
CONTRACT = (f"an ONNX model takes one input, float32 N x 3 x {IMAGE_HEIGHT} x {IMAGE_WIDTH} RGB "
            "in [0, 1] (N symbolic or 1), and gives as its first output N x 1 x h x w wire "
            f"probability with h = {IMAGE_HEIGHT} / k and w = {IMAGE_WIDTH} / k for one integer "
            "k (logits when the output's name contains 'logit' or its metadata says output: "
            "logits); docs/CONVENTIONS.md §4")
#: A grid patch whose mean wire probability is above this is a positive.
PATCH_THRESHOLD = 0.5
#: The metadata key and value that say the output is logits.
LOGITS_METADATA = ("output", "logits")
_FLOAT_OUTPUTS = ("tensor(float)", "tensor(double)", "tensor(float16)")


def is_onnx(method: str) -> bool:
    """Whether ``method`` names an ONNX model (``onnx:PATH``)."""
    return method.startswith(ONNX_PREFIX)


def onnx_path(method: str) -> str:
    """The model file's path of ``onnx:PATH``."""
    return method[len(ONNX_PREFIX):]


@dataclass(frozen=True)
class OnnxFace:
    """What a checked model offers: its input's and first output's names, the output's stride
    ``k`` and whether its values are logits."""

    input_name: str
    output_name: str
    stride: int
    logits: bool

    @property
    def output_hw(self) -> tuple[int, int]:
        return IMAGE_HEIGHT // self.stride, IMAGE_WIDTH // self.stride


class _Refusal(Exception):
    """What is wrong with a model file (said with the file and the contract by the caller)."""


def _reason(exc: Exception) -> str:
    """An onnxruntime error in a few words: its last clause, on one line."""
    text = " ".join(str(exc).split())
    for cut in ("failed:", " : "):
        if cut in text:
            text = text.rsplit(cut, 1)[-1].strip()
    return text[:160] or type(exc).__name__


def _dims(shape) -> list:
    """A declared shape's dims: ints where fixed, None where symbolic or unknown."""
    return [d if isinstance(d, int) and d >= 0 else None for d in (shape or [])]


def _check_input(inputs) -> str:
    if len(inputs) != 1:
        names = ", ".join(repr(i.name) for i in inputs)
        raise _Refusal(f"it has {len(inputs)} inputs ({names or 'none'}), not one")
    i = inputs[0]
    if i.type != "tensor(float)":
        raise _Refusal(f"its input {i.name!r} is {i.type}, not float32 (tensor(float))")
    dims = _dims(i.shape)
    if len(dims) != 4:
        raise _Refusal(f"its input {i.name!r} has rank {len(dims)} (shape {i.shape}), not 4 "
                       "(N x 3 x H x W)")
    n, c, h, w = dims
    if c is not None and c != 3:
        raise _Refusal(f"its input {i.name!r} has {c} channel(s), not 3 (RGB)")
    if n is not None and n != 1:
        raise _Refusal(f"its input {i.name!r} has a fixed batch of {n}; give it a batch of 1 "
                       "or a symbolic one")
    if (h is not None and h != IMAGE_HEIGHT) or (w is not None and w != IMAGE_WIDTH):
        raise _Refusal(f"its input {i.name!r} is {h or 'H'} x {w or 'W'} (H x W), not the "
                       f"camera's {IMAGE_HEIGHT} x {IMAGE_WIDTH}")
    return i.name


def _check_output_decl(outputs):
    if not outputs:
        raise _Refusal("it has no output")
    o = outputs[0]
    if o.type not in _FLOAT_OUTPUTS:
        raise _Refusal(f"its output {o.name!r} is {o.type}, not a float tensor")
    dims = _dims(o.shape)
    if o.shape is not None and len(dims) != 4:
        raise _Refusal(f"its output {o.name!r} has rank {len(dims)} (shape {o.shape}), not 4 "
                       "(N x 1 x h x w)")
    if len(dims) == 4 and dims[1] is not None and dims[1] != 1:
        raise _Refusal(f"its output {o.name!r} has {dims[1]} channels, not 1 (the wire "
                       "probability)")
    return o


def _stride_of(shape: tuple, name: str) -> int:
    """The integer stride k of an output of ``shape`` for one camera frame."""
    if len(shape) != 4:
        raise _Refusal(f"its output {name!r} is {' x '.join(map(str, shape))} for a 1 x 3 x "
                       f"{IMAGE_HEIGHT} x {IMAGE_WIDTH} input: rank {len(shape)}, not 4 "
                       "(N x 1 x h x w)")
    n, c, h, w = shape
    if n != 1 or c != 1:
        raise _Refusal(f"its output {name!r} is {n} x {c} x {h} x {w} for a 1 x 3 x "
                       f"{IMAGE_HEIGHT} x {IMAGE_WIDTH} input, not 1 x 1 x h x w")
    k = IMAGE_HEIGHT // h if h else 0
    if not (h and w and k * h == IMAGE_HEIGHT and k * w == IMAGE_WIDTH):
        raise _Refusal(f"its output {name!r} is {h} x {w} (h x w) for a {IMAGE_HEIGHT} x "
                       f"{IMAGE_WIDTH} input: not the input size over one integer stride k")
    return k


def _open(path: Path):
    """(onnxruntime session, :class:`OnnxFace`) of the model file at ``path``; _Refusal
    saying what is wrong."""
    if not path.exists():
        raise _Refusal("no such file")
    if not path.is_file():
        raise _Refusal("it is a folder, not a model file")
    try:
        import onnxruntime as ort
    except ImportError:
        raise MethodError(f"ONNX model {path}: running it needs the onnxruntime package "
                          "(pip install onnxruntime)") from None
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.log_severity_level = 3  # errors only: the refusals say what matters
    try:
        session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime's own error types, for a file that is no model
        raise _Refusal(f"it is not an ONNX model that loads ({_reason(exc)})") from None
    name = _check_input(session.get_inputs())
    out = _check_output_decl(session.get_outputs())
    probe = np.zeros((1, 3, IMAGE_HEIGHT, IMAGE_WIDTH), np.float32)
    try:
        (y,) = session.run([out.name], {name: probe})
    except Exception as exc:
        raise _Refusal(f"running it on a 1 x 3 x {IMAGE_HEIGHT} x {IMAGE_WIDTH} frame failed "
                       f"({_reason(exc)})") from None
    stride = _stride_of(tuple(np.shape(y)), out.name)
    meta = session.get_modelmeta().custom_metadata_map or {}
    key, value = LOGITS_METADATA
    logits = "logit" in out.name.lower() or str(meta.get(key, "")).strip().lower() == value
    return session, OnnxFace(name, out.name, stride, logits)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    """1 / (1 + e^-z) without overflow (tanh form)."""
    return 0.5 * (1.0 + np.tanh(0.5 * z))


class OnnxDetector:
    """An ONNX wire-segmentation model behind the methods' face (module docstring): its wire
    map through the band line step.  Build with :func:`load_onnx`.  ``name``: the method as
    given (``onnx:PATH``); ``path``: the model file (absolute); ``face``: its checked
    :class:`OnnxFace`; ``band``: the band step's :class:`~detector.lines.band.BandParams`
    (its defaults)."""

    patch_size = PATCH_SIDE
    is_patch_method = True

    def __init__(self, path, name: str | None = None):
        given = str(path)
        self.path = Path(path).absolute()
        self.name = name or f"{ONNX_PREFIX}{given}"
        try:
            self.session, self.face = _open(self.path)
        except _Refusal as why:
            raise self.refusal(given, str(why)) from None
        self.band = BandParams()

    def refusal(self, given: str, why: str) -> Exception:
        """The one-line error for the file ``given`` that is not such a model (``why``: what
        is wrong with it); a method built on this one says it in its own words."""
        return MethodError(f"ONNX model {given}: {why}; {CONTRACT}")

    def __reduce__(self):
        return load_onnx, (str(self.path), self.name)

    def __repr__(self) -> str:
        f = self.face
        return (f"OnnxDetector({self.name!r}, stride={f.stride}, "
                f"{'logits' if f.logits else 'probability'})")

    # -- the model's map -----------------------------------------------------------------
    def wire_map(self, image) -> np.ndarray:
        """(H, W) float64 wire probability of a camera frame at the input size: the model's
        output (through a sigmoid for logits), each value repeated over its k × k block."""
        return self._wire_map(_as_image(image, self.name))

    def _wire_map(self, img: np.ndarray) -> np.ndarray:
        rgb = img if img.ndim == 3 else np.repeat(img[..., None], 3, axis=2)
        x = np.ascontiguousarray(rgb.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0
        f = self.face
        (y,) = self.session.run([f.output_name], {f.input_name: x})
        h, w = f.output_hw
        if np.shape(y) != (1, 1, h, w):
            raise MethodError(f"ONNX model {self.name}: its output was {np.shape(y)} on a "
                              f"frame, after {(1, 1, h, w)} when it was loaded")
        z = np.asarray(y, dtype=np.float64)[0, 0]
        if f.logits:
            if np.isnan(z).any():
                raise MethodError(f"ONNX model {self.name}: its output holds NaN")
            p = _sigmoid(z)
        else:
            if not np.isfinite(z).all():
                raise MethodError(f"ONNX model {self.name}: its output holds NaN or infinite "
                                  "values, not a probability")
            p = np.clip(z, 0.0, 1.0)
        k = f.stride
        return p if k == 1 else np.repeat(np.repeat(p, k, axis=0), k, axis=1)

    # -- the grid ------------------------------------------------------------------------
    def grid_boxes(self, shape) -> np.ndarray:
        """(N, 2) top-left (row, col) of the grid patches (12 × 12, stride 9)."""
        return grid_boxes(*shape[:2], PATCH_SIDE)

    def patch_scores(self, image, ignore=None) -> tuple[np.ndarray, np.ndarray]:
        """(scores (N,): the wire map's mean over each grid patch, valid (N,): the patches
        whose centre is off ``ignore``)."""
        img = _as_image(image, self.name)
        return self._patch_scores(self._wire_map(img), img.shape[:2], ignore)

    def _patch_scores(self, wire: np.ndarray, shape, ignore):
        boxes = self.grid_boxes(shape)
        m = PATCH_SIDE
        r, c = boxes[:, 0], boxes[:, 1]
        # the summed-area table (a zero row and column first) is read on the patches' top and
        # bottom rows only, so its sums along the rows are taken on those rows alone: each
        # row's own sums, the same values
        rows = np.unique(np.concatenate([r, r + m]))
        ii = np.zeros((len(rows), wire.shape[1] + 1))
        inner = rows > 0
        ii[inner, 1:] = wire.cumsum(0)[rows[inner] - 1].cumsum(1)
        top, bottom = np.searchsorted(rows, r), np.searchsorted(rows, r + m)
        scores = (ii[bottom, c + m] - ii[top, c + m] - ii[bottom, c] + ii[top, c]) / (m * m)
        valid = np.ones(len(boxes), bool)
        if ignore is not None:
            valid = ~points_on_mask(ignore, box_centres_uv(boxes, m), shape)
        return scores, valid

    # -- the face ------------------------------------------------------------------------
    def detect(self, image, *, rng=None, ignore=None) -> Detection:
        """The wire's line in a (240, 320, 3) RGB (or (240, 320) grey) uint8 camera frame.

        ``rng`` seeds the band step's RANSAC (default: a fixed seed 0); ``ignore``: (H, W)
        bool, the pixels to disregard; None: the robot's own gripper
        (:func:`detector.robot.robot_mask`)."""
        img = _as_image(image, self.name)
        ignore = resolve_ignore(ignore, img.shape)
        scores, valid = self._patch_scores(self._wire_map(img), img.shape[:2], ignore)
        return self.detection_from_scores(img, scores, valid, rng=rng, ignore=ignore)

    def detection_from_patch_labels(self, image, positive, *, rng=None, ignore=None):
        """The line step on given grid labels (``positive`` (N,) bool in :meth:`grid_boxes`
        order) instead of the model's: with labels from the wire mask, the line step's
        ceiling (``evaluate --oracle-patches``)."""
        img = _as_image(image, self.name)
        ignore = resolve_ignore(ignore, img.shape)
        boxes = self.grid_boxes(img.shape)
        positive = np.asarray(positive, dtype=bool).reshape(-1)
        if positive.shape != (len(boxes),):
            raise DetectorError(f"{positive.size} patch labels for a grid of {len(boxes)}")
        valid = np.ones(len(boxes), bool) if ignore is None else \
            ~points_on_mask(ignore, box_centres_uv(boxes, PATCH_SIDE), img.shape[:2])
        return self.detection_from_scores(img, positive.astype(np.float64), valid, rng=rng,
                                          ignore=ignore)

    def detection_from_scores(self, img, scores, valid, *, rng=None, ignore=None) -> Detection:
        """Grid scores (N,) in [0, 1] → positives → the band step → Detection with the grid's
        decisions."""
        shape = img.shape[:2]
        boxes = self.grid_boxes(shape)
        pos = (scores > PATCH_THRESHOLD) & valid
        d = detection_from_band(box_centres_uv(boxes, PATCH_SIDE)[pos], shape,
                                weights=scores[pos], gray=img, ignore=ignore,
                                n_patches=int(valid.sum()), params=self.band, rng=rng)
        return with_patches(d, boxes, pos, PATCH_SIDE, shape, ignore)


def load_onnx(path, name: str | None = None) -> OnnxDetector:
    """The detector of the ONNX model file at ``path`` (``name``: the method as given, default
    ``onnx:PATH``); :class:`~detector.validate.MethodError` in one line, naming the file, what
    is wrong and the contract (:data:`CONTRACT`), for a file that is not such a model."""
    text = str(path)
    if not text:
        raise MethodError(f"{ONNX_PREFIX}: give the model's file, as {ONNX_FORM}")
    return OnnxDetector(text, name)


def _as_image(image, name: str) -> np.ndarray:
    """A C-contiguous (240, 320, 3) or (240, 320) uint8 camera frame (validated)."""
    if isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3 \
            and image.shape[2] in (3, 4):
        check_min_side(image, PATCH_SIDE)
        img = np.ascontiguousarray(image[..., :3])
    else:
        img = as_gray_uint8(image, min_side=PATCH_SIDE)
    if img.shape[:2] != (IMAGE_HEIGHT, IMAGE_WIDTH):
        raise DetectorError(f"image is {img.shape[1]} x {img.shape[0]}; ONNX model {name} takes "
                            f"the hand-eye camera's {IMAGE_WIDTH} x {IMAGE_HEIGHT} frames "
                            "(docs/CONVENTIONS.md §4)")
    return img

