"""``ahsl-plus``: the project's best wire detector (AHSL's patch pipeline, extended).

Pipeline for one frame (all stages vectorised, one thread):

1. **Patch features** (:mod:`detector.plusfeat`): intensity and contrast, colour, gradient
   orientation and coherence, strand texture (band-pass energy, LBP histogram), multi-scale
   bar (Hessian) response, all relative to the frame as well, read at the 26 × 35 grid of
   12 × 12 patches at stride 9 from whole-image maps.
2. **Patch classifier with auto-context**: a small MLP scores every patch; a second MLP sees
   the same features plus the first one's scores of the neighbouring patches (around it,
   along and across its ridge orientation) — a wire is a long straight band.  Each MLP is
   stored as plain arrays and evaluated by :class:`MLPArrays` (numpy, checked against
   scikit-learn's ``predict_proba``).
3. **Own body**: patches whose centre falls on the ``ignore`` mask (the robot's own gripper,
   a fixed asset) are disregarded, and so are those pixels in the line step.
4. **Band-aware line step** (:mod:`detector.band`): band hypotheses from the positive
   patches (weighted by their scores), each centred between the band's edges and refined
   from the wire's two silhouette edges in the colour image.
5. **Frame-level decision**: a logistic model scores each hypothesis from its evidence
   (patch support, coverage of the visible line, edge contrast and agreement, …); the best
   one is the wire if its score reaches the threshold chosen on the training frames, else
   "no wire".

The model file (``save`` / :func:`load_plus`) is one ``.npz`` of float64 arrays and a JSON
``metadata`` string; it loads with ``allow_pickle=False``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from conventions import atomic_path

from ._validate import DetectorError, as_gray_uint8, check_min_side, check_model_method, read_npz
from .band import BandFit, BandParams, band_evidence_vector, band_hypotheses
from .core import bundled_model_path, with_patches
from .detection import Detection
from .line import line_endpoints, theta_lambda_from_line
from .model import FORMAT  # one model file format for every method; its metadata names it
from .patches import points_on_mask
from .plusfeat import (
    CONTEXT_NAMES,
    CONTEXT_VALUES,
    FEATURE_NAMES,
    M,
    context_features,
    grid_centres_uv,
    grid_shape,
    image_features,
)
from .robot import resolve_ignore

__all__ = ["AhslPlus", "PlusParams", "MLPArrays", "LogisticArrays", "TreeEnsembleArrays",
           "load_plus", "hypothesis_features", "HYPOTHESIS_FEATURES", "PLUS_FORMAT_VERSION",
           "default_plus_model_path"]

PLUS_METHOD = "ahsl-plus"
PLUS_FORMAT_VERSION = 1

HYPOTHESIS_FEATURES = (
    "n_inliers", "log_weight", "mean_weight", "coverage", "length_frac", "half_extent_px",
    "edge_ok", "edge_chunks_frac", "log_edge_contrast", "edge_width_px", "edge_resid_px",
    "inlier_share", "abs_theta_deg", "edge_sides", "edge_balance", "rank", "rel_weight",
    "n_hyps", "log_n_pos", "log_sum_p", "reach_frac",
)  # fmt: skip


def default_plus_model_path() -> Path:
    """The bundled model: ``assets/models/ahslplus_default.npz`` in the package's assets."""
    return bundled_model_path(PLUS_METHOD)


# ----------------------------------------------------------------------------- predictors
@dataclasses.dataclass(frozen=True)
class MLPArrays:
    """A fitted binary MLP (ReLU hidden layers, logistic output) as plain arrays.

    ``mean``/``scale`` standardise the inputs; ``weights[i]`` (n_in, n_out) and ``biases[i]``
    (n_out,) are scikit-learn's ``coefs_`` / ``intercepts_``.
    """

    mean: np.ndarray
    scale: np.ndarray
    weights: tuple
    biases: tuple

    @classmethod
    def from_sklearn(cls, scaler, mlp) -> MLPArrays:
        if getattr(mlp, "out_activation_", "logistic") != "logistic" or mlp.activation != "relu":
            raise DetectorError("MLPArrays supports binary relu MLPs with a logistic output")
        return cls(np.asarray(scaler.mean_, np.float64), np.asarray(scaler.scale_, np.float64),
                   tuple(np.asarray(w, np.float64) for w in mlp.coefs_),
                   tuple(np.asarray(b, np.float64) for b in mlp.intercepts_))

    @property
    def n_features(self) -> int:
        return int(self.weights[0].shape[0])

    def logit(self, X: np.ndarray) -> np.ndarray:
        """(K,) output logits of raw inputs X (K, d)."""
        h = np.array(X, np.float64)  # a copy, standardised in place
        h -= self.mean
        h /= self.scale
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = h @ w
            h += b
            np.maximum(h, 0.0, out=h)
        return (h @ self.weights[-1] + self.biases[-1]).ravel()

    def proba(self, X: np.ndarray) -> np.ndarray:
        return _sigmoid(self.logit(X))

    def to_arrays(self, prefix: str) -> dict:
        out = {f"{prefix}mean": self.mean, f"{prefix}scale": self.scale}
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            out[f"{prefix}W{i}"] = w
            out[f"{prefix}b{i}"] = b
        return out

    @classmethod
    def from_arrays(cls, arrays: dict, prefix: str) -> MLPArrays:
        ws, bs = [], []
        i = 0
        while f"{prefix}W{i}" in arrays:
            ws.append(arrays[f"{prefix}W{i}"])
            bs.append(arrays[f"{prefix}b{i}"].reshape(-1))
            i += 1
        if not ws:
            raise DetectorError(f"model arrays have no layers for {prefix!r}")
        mlp = cls(arrays[f"{prefix}mean"].reshape(-1), arrays[f"{prefix}scale"].reshape(-1),
                  tuple(ws), tuple(bs))
        d = mlp.mean.shape[0]
        shapes_ok = mlp.scale.shape == (d,) and ws[0].shape[0] == d and ws[-1].shape[1] == 1
        for a, b, bias in zip(ws[:-1], ws[1:], bs[:-1], strict=True):
            shapes_ok &= a.shape[1] == b.shape[0] and bias.shape == (a.shape[1],)
        if not shapes_ok:
            raise DetectorError(f"model arrays for {prefix!r} have inconsistent shapes")
        return mlp


@dataclasses.dataclass(frozen=True)
class LogisticArrays:
    """Logistic regression on standardised inputs: p = σ(((x − mean)/scale) · coef + b)."""

    mean: np.ndarray
    scale: np.ndarray
    coef: np.ndarray
    intercept: float

    def logit(self, X: np.ndarray) -> np.ndarray:
        Z = (np.asarray(X, np.float64) - self.mean) / self.scale
        return Z @ self.coef + self.intercept

    def to_arrays(self, prefix: str) -> dict:
        return {f"{prefix}mean": self.mean, f"{prefix}scale": self.scale,
                f"{prefix}coef": self.coef, f"{prefix}intercept": np.array([self.intercept])}

    @classmethod
    def from_arrays(cls, arrays: dict, prefix: str) -> LogisticArrays:
        m = cls(arrays[f"{prefix}mean"].reshape(-1), arrays[f"{prefix}scale"].reshape(-1),
                arrays[f"{prefix}coef"].reshape(-1), float(arrays[f"{prefix}intercept"][0]))
        if not (m.mean.shape == m.scale.shape == m.coef.shape):
            raise DetectorError(f"model arrays for {prefix!r} have inconsistent shapes")
        return m


@dataclasses.dataclass(frozen=True)
class TreeEnsembleArrays:
    """A fitted binary ``HistGradientBoostingClassifier`` as plain arrays.

    Trees are padded to ``n_nodes`` nodes: ``feature`` (T, n) int, ``threshold`` (T, n)
    (a sample goes left when x[feature] <= threshold), ``left``/``right`` (T, n) child
    indices, ``leaf`` (T, n) bool, ``value`` (T, n) leaf values; ``baseline`` the raw
    prediction's constant and ``depth`` the deepest leaf.  Numeric features without missing
    values only (the patch features are always finite).
    """

    feature: np.ndarray
    threshold: np.ndarray
    left: np.ndarray
    right: np.ndarray
    leaf: np.ndarray
    value: np.ndarray
    baseline: float
    depth: int
    n_features: int

    @classmethod
    def from_sklearn(cls, clf, n_features: int) -> TreeEnsembleArrays:
        preds = [tp[0] for tp in clf._predictors]
        if any(len(tp) != 1 for tp in clf._predictors):
            raise DetectorError("TreeEnsembleArrays supports binary classifiers only")
        n = max(len(t.nodes) for t in preds)
        T = len(preds)
        feat = np.zeros((T, n), np.int64)
        thr = np.zeros((T, n))
        left = np.zeros((T, n), np.int64)
        right = np.zeros((T, n), np.int64)
        leaf = np.ones((T, n), bool)
        val = np.zeros((T, n))
        depth = 0
        for t, tree in enumerate(preds):
            nd = tree.nodes
            if np.any(nd["is_categorical"]):
                raise DetectorError("categorical splits are not supported")
            k = len(nd)
            feat[t, :k] = nd["feature_idx"]
            thr[t, :k] = nd["num_threshold"]
            left[t, :k] = nd["left"]
            right[t, :k] = nd["right"]
            leaf[t, :k] = nd["is_leaf"].astype(bool)
            val[t, :k] = nd["value"]
            depth = max(depth, int(nd["depth"].max()))
        base = float(np.asarray(clf._baseline_prediction).ravel()[0])
        return cls(feat, thr, left, right, leaf, val, base, depth, int(n_features))

    def _flat(self):
        """Flattened traversal tables (cached), all trees in one array of T·n nodes.

        Each tree is renumbered breadth first so that a split node's two children are
        neighbours (right = left + 1): one step is ``node = left_plus1[node] - go_left``.
        A leaf has threshold NaN (``x <= NaN`` is never true) and ``left_plus1`` its own
        index, so it stays put; a NaN input goes right at a split, as in the padded tables.
        """
        cache = self.__dict__.get("_flat_cache")
        if cache is None:
            T, n = self.feature.shape
            feat = np.zeros(T * n, np.intp)
            thr = np.full(T * n, np.nan)
            left_plus1 = np.arange(T * n, dtype=np.intp)
            value = np.zeros(T * n)
            for t in range(T):
                order, new_id = [0], {0: 0}  # breadth first from the root
                for old in order:  # (grows while iterated)
                    if not self.leaf[t, old]:
                        for child in (self.left[t, old], self.right[t, old]):
                            new_id[int(child)] = len(order)
                            order.append(int(child))
                for old in order:
                    k = t * n + new_id[old]
                    value[k] = self.value[t, old]
                    if not self.leaf[t, old]:
                        feat[k] = self.feature[t, old]
                        thr[k] = self.threshold[t, old]
                        left_plus1[k] = t * n + new_id[int(self.left[t, old])] + 1
            cache = (feat, thr, left_plus1, value, np.arange(T) * n)
            object.__setattr__(self, "_flat_cache", cache)
        return cache

    def logit(self, X: np.ndarray) -> np.ndarray:
        """(K,) raw predictions (log-odds) of X (K, d), all trees at once: every (sample,
        tree) pair descends one level per step (the deepest leaf bounds the steps)."""
        X = np.ascontiguousarray(X, np.float64)
        K, d = X.shape
        if K == 0:
            return np.zeros(0)
        feat, thr, left_plus1, value, roots = self._flat()
        xf = X.ravel()
        rowoff = (np.arange(K) * d)[:, None]
        node = np.broadcast_to(roots[None, :], (K, len(roots))).copy()
        for _ in range(self.depth):
            go_left = xf[rowoff + feat[node]] <= thr[node]
            node = left_plus1[node]
            node -= go_left
        return value[node].sum(axis=1) + self.baseline

    def to_arrays(self, prefix: str) -> dict:
        return {f"{prefix}feature": self.feature, f"{prefix}threshold": self.threshold,
                f"{prefix}left": self.left, f"{prefix}right": self.right,
                f"{prefix}leaf": self.leaf, f"{prefix}value": self.value,
                f"{prefix}meta": np.array([self.baseline, self.depth, self.n_features])}

    @classmethod
    def from_arrays(cls, arrays: dict, prefix: str) -> TreeEnsembleArrays:
        meta = arrays[f"{prefix}meta"].reshape(-1)
        te = cls(arrays[f"{prefix}feature"].astype(np.int64),
                 arrays[f"{prefix}threshold"], arrays[f"{prefix}left"].astype(np.int64),
                 arrays[f"{prefix}right"].astype(np.int64), arrays[f"{prefix}leaf"] > 0.5,
                 arrays[f"{prefix}value"], float(meta[0]), int(meta[1]), int(meta[2]))
        shp = te.feature.shape
        n = shp[1]
        ok = all(a.shape == shp for a in (te.threshold, te.left, te.right, te.leaf, te.value))
        ok &= bool(np.all((te.left >= 0) & (te.left < n) & (te.right >= 0) & (te.right < n)))
        ok &= bool(np.all((te.feature >= 0) & (te.feature < max(1, te.n_features))))
        if not ok:
            raise DetectorError(f"model arrays for {prefix!r} are not a valid tree ensemble")
        return te


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(z, np.float64)))


# ----------------------------------------------------------------------------- hypotheses
def hypothesis_features(hyps: list[BandFit], n_pos: int, sum_p: float,
                        shape: tuple[int, int]) -> np.ndarray:
    """(len(hyps), len(HYPOTHESIS_FEATURES)) evidence of each band hypothesis of a frame.

    The band's own evidence (:func:`detector.band.band_evidence_vector`), its edge
    refinement's sides and balance, its rank and weight relative to the frame's strongest
    hypothesis, the frame's patch evidence (number of positives, summed score) and how far
    the line must be extrapolated to the centre row (``reach_frac``: from the band's middle,
    over the image diagonal; λ's sensitivity to an angle error).
    """
    if not hyps:
        return np.zeros((0, len(HYPOTHESIS_FEATURES)))
    h, w = shape
    diag = math.hypot(h, w)
    wmax = max(hh.weight for hh in hyps)
    rows = []
    for k, hh in enumerate(hyps):
        ev = band_evidence_vector(hh, n_pos, shape)
        inl = hh.inliers
        # middle of the band along the line, and where the line meets the centre row
        reach = 0.0
        if hh.ok and abs(hh.direction[1]) > 1e-9:
            t_cross = ((h - 1) / 2.0 - hh.point[1]) / hh.direction[1]
            reach = abs(t_cross) / diag
        rows.append(np.concatenate([ev, [
            float(hh.edge_sides), float(hh.edge_balance), float(k), hh.weight / max(wmax, 1e-9),
            float(len(hyps)), math.log1p(n_pos), math.log1p(sum_p), min(reach, 5.0),
        ]]))
        del inl
    return np.asarray(rows)


# ----------------------------------------------------------------------------- detector
@dataclasses.dataclass(frozen=True)
class PlusParams:
    """The detector's knobs (stored in the model file).

    ``patch_threshold``: score above which a patch counts as wire; ``candidate_threshold``:
    first-stage score above which the context stage looks at a patch (others keep score 0);
    ``n_refine``: band hypotheses refined from the image's edges and scored;
    ``min_score``: the frame-level decision's threshold on the best hypothesis' logit
    (``None``: the band step's own rule, :func:`detector.band.detection_from_band`);
    ``band``: the :class:`~detector.band.BandParams` as a dict; ``zero_features``: names of
    patch features held at 0 (ablation studies: the model cannot use them).
    """

    patch_threshold: float = 0.5
    candidate_threshold: float = 0.05
    n_refine: int = 3
    min_score: float | None = 0.0
    max_abs_theta_deg: float = 89.0
    band: dict = dataclasses.field(default_factory=lambda: dataclasses.asdict(BandParams()))
    zero_features: tuple = ()

    def band_params(self) -> BandParams:
        known = {f.name for f in dataclasses.fields(BandParams)}
        return BandParams(**{k: v for k, v in self.band.items() if k in known})


_VALUE_IDX = [FEATURE_NAMES.index(c) for c in CONTEXT_VALUES]


class AhslPlus:
    """The ``ahsl-plus`` detector: a patch MLP, a context stage, the band line step and a
    frame-level decision.  Build with :func:`detector.plustrain.train_plus` or
    :func:`load_plus`.

    ``stage1``: :class:`MLPArrays` on the patch features; ``stage2``: ``None`` (no context),
    an :class:`MLPArrays` (all patches) or a :class:`TreeEnsembleArrays` (the candidate
    patches only) on the features plus the context of the first stage's scores;
    ``verifier``: :class:`LogisticArrays` on :data:`HYPOTHESIS_FEATURES` (or ``None`` with
    ``params.min_score`` None).
    """

    name = PLUS_METHOD

    def __init__(self, stage1: MLPArrays, stage2, verifier: LogisticArrays | None,
                 params: PlusParams, training: dict | None = None):
        nf, nc = len(FEATURE_NAMES), len(CONTEXT_NAMES)
        if stage1.n_features != nf or (stage2 is not None and stage2.n_features != nf + nc):
            raise DetectorError(
                f"the patch classifiers expect {stage1.n_features} / "
                f"{None if stage2 is None else stage2.n_features} features; this code computes "
                f"{nf} (+{nc} context): retrain the model")
        if verifier is not None and verifier.coef.shape[0] != len(HYPOTHESIS_FEATURES):
            raise DetectorError("the frame-level model does not match this code; retrain it")
        if verifier is None and params.min_score is not None:
            raise DetectorError("a frame-level threshold needs a frame-level model")
        self.stage1 = stage1
        self.stage2 = stage2
        self.verifier = verifier
        self.params = params
        self.band_params = params.band_params()
        self.training = dict(training or {})

    # -- stages ------------------------------------------------------------------------
    def patch_scores(self, image, ignore=None) -> tuple[np.ndarray, np.ndarray, dict]:
        """(scores (N,) in [0, 1] of the grid patches, valid (N,) bool, extras)."""
        img = _as_image(image)
        h, w = img.shape[:2]
        feats, extras = image_features(img)
        if self.params.zero_features:
            feats[:, [FEATURE_NAMES.index(f) for f in self.params.zero_features]] = 0.0
        cen = grid_centres_uv(h, w)
        valid = np.ones(len(cen), dtype=bool)
        if ignore is not None:
            valid = ~points_on_mask(ignore, cen, (h, w))
        z = self.stage1.logit(feats)
        if isinstance(self.stage2, TreeEnsembleArrays):
            # the tree stage scores the candidate patches only: their context alone
            cand = np.flatnonzero(valid & (z > _logit(self.params.candidate_threshold)))
            ctx = context_features(z, extras["ridge_dir"], grid_shape(h, w), valid=valid,
                                   values=feats[:, _VALUE_IDX], rows=cand)
            z2 = np.full(len(z), -30.0)
            z2[cand] = self.stage2.logit(np.concatenate([feats[cand], ctx], axis=1))
            z = z2
        elif self.stage2 is not None:
            ctx = context_features(z, extras["ridge_dir"], grid_shape(h, w), valid=valid,
                                   values=feats[:, _VALUE_IDX])
            z = self.stage2.logit(np.concatenate([feats, ctx], axis=1))
        extras["image"] = img
        return _sigmoid(z), valid, extras

    def hypotheses(self, image, *, rng=None, ignore=None):
        """(band hypotheses, their evidence (K, len(HYPOTHESIS_FEATURES)), scores, valid,
        positives mask) of a frame; ``ignore`` as resolved by :meth:`detect`."""
        p, valid, ex = self.patch_scores(image, ignore)
        hyps, F, pos = self._hypotheses_from_scores(ex["image"], p, valid, rng, ignore)
        return hyps, F, p, valid, pos

    def _hypotheses_from_scores(self, img, p, valid, rng, ignore):
        h, w = img.shape[:2]
        cen = grid_centres_uv(h, w)
        pos = (p > self.params.patch_threshold) & valid
        hyps = band_hypotheses(cen[pos], (h, w), weights=p[pos], gray=img, ignore=ignore,
                               params=self.band_params, rng=rng,
                               n_refine=self.params.n_refine)
        hyps = hyps[: max(1, self.params.n_refine)]
        F = hypothesis_features(hyps, int(pos.sum()), float(p[valid].sum()), (h, w))
        return hyps, F, pos

    @property
    def patch_size(self) -> int:
        """The side m (px) of the grid's patches."""
        return int(M)

    def grid_boxes(self, shape) -> np.ndarray:
        """(N, 2) top-left (row, col) of the grid patches of an image of ``shape``, in the
        order of the scores (the same grid as AHSL's: m = 12, stride 9)."""
        return np.rint(grid_centres_uv(*shape[:2])[:, ::-1] - (M - 1) / 2.0).astype(np.int64)

    # -- the face ----------------------------------------------------------------------
    def detect(self, image, *, rng=None, ignore=None) -> Detection:
        """Detect the wire in an (H, W, 3) RGB (or (H, W) grey) uint8 frame.

        ``rng`` seeds the line step's RANSAC (default: a fixed seed 0, so a frame always
        gives the same answer); ``ignore``: (H, W) bool, pixels to disregard; None: the
        robot's own gripper (:func:`detector.robot.robot_mask`).
        """
        img = _as_image(image)
        ignore = resolve_ignore(ignore, img.shape)
        p, valid, _ = self.patch_scores(img, ignore)
        return self.detection_from_scores(img, p, valid, rng=rng, ignore=ignore)

    def detection_from_patch_labels(self, image, positive, *, rng=None, ignore=None):
        """The line step and frame decision on given grid labels (``positive`` (N,) bool in
        :meth:`grid_boxes` order) instead of the classifier's: with labels from the wire mask,
        the line step's ceiling (``evaluate --oracle-patches``)."""
        img = _as_image(image)
        ignore = resolve_ignore(ignore, img.shape)
        cen = grid_centres_uv(*img.shape[:2])
        positive = np.asarray(positive, dtype=bool).reshape(-1)
        if positive.shape != (len(cen),):
            raise DetectorError(f"{positive.size} patch labels for a grid of {len(cen)}")
        valid = np.ones(len(cen), bool) if ignore is None else \
            ~points_on_mask(ignore, cen, img.shape[:2])
        return self.detection_from_scores(img, positive.astype(np.float64), valid, rng=rng,
                                          ignore=ignore)

    def detection_from_scores(self, img, p, valid, *, rng=None, ignore=None) -> Detection:
        """Grid scores ``p`` (N,) in [0, 1] → band hypotheses → frame decision → Detection."""
        hyps, F, pos = self._hypotheses_from_scores(img, p, valid, rng, ignore)
        shape = img.shape[:2]
        cen = grid_centres_uv(*shape)[pos]
        common = dict(n_patches=int(valid.sum()), n_positives=int(pos.sum()), centres_uv=cen)
        d = self._decide(hyps, F, shape, common)
        return with_patches(d, self.grid_boxes(shape), pos, M, shape, ignore)

    def _decide(self, hyps, F, shape, common) -> Detection:
        if not hyps:
            return Detection(False, n_inliers=0, inliers=np.zeros(len(common["centres_uv"]),
                                                                  bool), **common)
        if self.params.min_score is None:  # the band step's own rule on the best band
            best, found = hyps[0], _band_rule(hyps[0], self.band_params)
        else:
            s = self.verifier.logit(F)
            k = int(np.argmax(s))
            best, found = hyps[k], bool(s[k] >= self.params.min_score)
        tl = theta_lambda_from_line(best.point, best.direction, shape,
                                    self.params.max_abs_theta_deg)
        inl = best.inliers
        if tl is None or not found:
            return Detection(False, n_inliers=int(inl.sum()), inliers=inl, **common)
        return Detection(True, theta_deg=float(tl[0]), lambda_px=float(tl[1]),
                         n_inliers=int(inl.sum()), inliers=inl,
                         endpoints_uv=line_endpoints(best.point, best.direction, shape),
                         **common)

    # -- persistence -------------------------------------------------------------------
    def to_arrays(self) -> dict:
        arrays = self.stage1.to_arrays("s1_")
        if self.stage2 is not None:
            arrays.update(self.stage2.to_arrays("s2_"))
        if self.verifier is not None:
            arrays.update(self.verifier.to_arrays("ver_"))
        return arrays

    def stage2_kind(self) -> str:
        if self.stage2 is None:
            return "none"
        return "trees" if isinstance(self.stage2, TreeEnsembleArrays) else "mlp"

    def with_params(self, **changes) -> AhslPlus:
        """A copy with some parameters changed (the models are shared)."""
        return AhslPlus(self.stage1, self.stage2, self.verifier,
                        dataclasses.replace(self.params, **changes), self.training)

    def save(self, path) -> Path:
        """Write the model file atomically (plain arrays + JSON metadata); returns the path."""
        meta = {
            "format": FORMAT, "format_version": PLUS_FORMAT_VERSION,
            "method": PLUS_METHOD, "params": dataclasses.asdict(self.params),
            "stage2": self.stage2_kind(), "verifier": self.verifier is not None,
            "feature_names": list(FEATURE_NAMES), "context_names": list(CONTEXT_NAMES),
            "hypothesis_features": list(HYPOTHESIS_FEATURES), "training": self.training,
        }
        payload = {k: np.asarray(v, np.float64) for k, v in self.to_arrays().items()}
        payload["metadata"] = np.array(json.dumps(meta, sort_keys=True))
        path = Path(path)
        with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **payload)
        return path


def load_plus(path=None) -> AhslPlus:
    """Load an ``ahsl-plus`` model file (``None``: the bundled one); never unpickles."""
    path = default_plus_model_path() if path is None else Path(path)
    bad = f"model file {path} is not a wiregrasp ahsl-plus model"
    if not path.is_file():
        raise DetectorError(f"model file {path} does not exist; train one with `wiregrasp "
                            "train --method ahsl-plus --data DIR --out MODEL` or pass an "
                            "existing --model")
    z = read_npz(path, bad)
    check_model_method(z, path, PLUS_METHOD, FORMAT)
    if "metadata" not in z:
        raise DetectorError(f"{bad} (no metadata); retrain it")
    try:
        meta = json.loads(str(z["metadata"][()]))
        arrays = {k: np.array(v, dtype=np.float64) for k, v in z.items() if k != "metadata"}
    except (ValueError, TypeError) as exc:
        raise DetectorError(f"{bad} ({type(exc).__name__}: {exc}); retrain it") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT \
            or meta.get("method") != PLUS_METHOD:
        raise DetectorError(f"{bad} (metadata format/method)")
    if meta.get("format_version") != PLUS_FORMAT_VERSION:
        raise DetectorError(f"model file {path} has format version "
                            f"{meta.get('format_version')!r}; this code reads "
                            f"{PLUS_FORMAT_VERSION}: retrain it")
    if list(meta.get("feature_names", [])) != list(FEATURE_NAMES) or \
            list(meta.get("context_names", [])) != list(CONTEXT_NAMES) or \
            list(meta.get("hypothesis_features", [])) != list(HYPOTHESIS_FEATURES):
        raise DetectorError(f"model file {path} was trained with other features; retrain it")
    if not all(np.all(np.isfinite(a)) for a in arrays.values()):
        raise DetectorError(f"model file {path} holds non-finite numbers; retrain it")
    try:
        stage1 = MLPArrays.from_arrays(arrays, "s1_")
        kind = meta.get("stage2", "none")
        stage2 = (None if kind == "none" else
                  TreeEnsembleArrays.from_arrays(arrays, "s2_") if kind == "trees" else
                  MLPArrays.from_arrays(arrays, "s2_"))
        verifier = LogisticArrays.from_arrays(arrays, "ver_") if meta.get("verifier") else None
        raw = dict(meta["params"])
        raw["zero_features"] = tuple(raw.get("zero_features", ()))
        params = PlusParams(**{f.name: raw[f.name] for f in dataclasses.fields(PlusParams)
                               if f.name in raw})
    except (KeyError, TypeError, ValueError) as exc:
        raise DetectorError(f"{bad} (incomplete: {exc}); retrain it") from None
    return AhslPlus(stage1, stage2, verifier, params, meta.get("training"))


def _band_rule(fit: BandFit, p: BandParams) -> bool:
    return bool(fit) and fit.n_inliers >= p.min_inliers and fit.length_px >= p.min_length_px \
        and fit.coverage >= p.min_coverage


def _logit(q: float) -> float:
    q = min(max(float(q), 1e-9), 1 - 1e-9)
    return math.log(q / (1 - q))


def _as_image(image) -> np.ndarray:
    """A C-contiguous (H, W, 3) uint8 RGB or (H, W) uint8 grey image (validated)."""
    if isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3 \
            and image.shape[2] in (3, 4):
        check_min_side(image, M)
        return np.ascontiguousarray(image[..., :3])
    return as_gray_uint8(image, min_side=M)
