"""Training the AHSL detector (paper §3.1.1): patches → features → SVC, then thresholds.

``samples`` is an iterable of tuples ``(image, boxes, labels)`` or
``(image, boxes, labels, truth)``:

- ``image``: (H, W) or (H, W, 3) uint8 frame (any accepted form, see the validator);
- ``boxes``: (K, 2) int array of patch top-left (row, col), patch size m, anywhere in the image
  (e.g. from :func:`sample_boxes`);
- ``labels``: (K,) in {+1 (wire), −1 (background)};
- ``truth`` (optional): a mapping with ``has_wire, theta_deg, lambda_px`` (docs/CONVENTIONS.md
  §3) for
  the whole frame. Frames with truth are used after fitting to choose the line step's free
  knobs on their full-grid detections: the no-wire rule's share (``min_share``, from
  ``SHARE_CANDIDATES``, :func:`choose_share`; its counts are ``MIN_LINE_PATCHES``) and, unless
  given, RANSAC's inlier distance (``ransac_threshold_px``, from ``RANSAC_BAND_STRIDES``); with
  no truth at all the defaults of :class:`Params` stay and the inlier distance is one stride.

The no-wire rule: the paper has none (eq. 18 scores the line fitted on every test sample, and
its samples show the wire).  A frame is "no wire" when its line holds fewer than
``MIN_LINE_PATCHES`` patches or less than the share ``min_share`` of the positive patches.
Counts of positives and inliers chosen to keep one classifier's false positives off frames
without a wire (22 and 29 for the bundled model before) turn away the short or narrow wires
that a better classifier finds, all of whose patches lie on the line; a share holds none of
them back.

RANSAC's inlier distance, read from the paper: §2.4.2 gives the iteration count (eq. 17) but
no distance; its inliers are the candidate patches "which lie in the area of ground wire" and
its outliers those "outside the area of the ground wire".  The wire's area is as wide as the
wire in view: about 17 px in the paper's images (§3.2 sizes the 12 px patch as the square
inside the wire's circle), 12 to 37 px in sets A and B, wider near the grasp.  So the
distance is chosen like the paper's other empirical settings: on the training frames, the one
of one to three strides that gives the most accurate frames (the winner is refined by total
least squares through its inliers, so a band as wide as the wire puts the line on its centre,
where a band of one stride takes one edge of a wide wire).  The line is then placed on the
wire's centre (``band_centre``, :func:`detector.band.centre_on_band`): between the band's
edges and the wire's two silhouettes in the frame, as ``ahsl-plus``'s band step does.  Through
the inliers alone, the line still follows the patches that lie along one side of a wire
cut by the image border or an obstacle (perfect patch labels through this line step: 0.912 /
0.916 on the seed-900 test sets A / B without it, 0.946 / 0.936 with it).

Each image is filtered once and its LBP computed once; features are read at its boxes.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from ._validate import DetectorError, as_gray_uint8, check_int
from .core import MIN_LINE_PATCHES, Detector, Params
from .features import patch_features
from .filter import _homomorphic
from .lbp import _lbp_codes
from .metrics import is_correct
from .patches import check_boxes, stride
from .robot import resolve_ignore
from .svm import fit_svm

__all__ = [
    "train", "sample_boxes", "choose_thresholds", "iter_samples", "initial_subset",
    "THRESHOLD_CANDIDATES", "RANSAC_BAND_STRIDES", "SHARE_CANDIDATES", "choose_share",
]

THRESHOLD_CANDIDATES = tuple(range(2, 61))
#: ``min_share`` values tried by ``train``
SHARE_CANDIDATES = tuple(round(0.05 * k, 2) for k in range(20))
#: RANSAC inlier distances tried when ``train`` is not given one, in strides of the grid
RANSAC_BAND_STRIDES = (1.0, 1.5, 2.0, 2.5, 3.0)


def sample_boxes(
    mask,
    m: int = 12,
    *,
    n_pos: int = 40,
    n_neg: int = 40,
    pos_coverage: float = 0.6,
    rng=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Random training boxes from a wire mask (nonzero = visible wire pixel).

    Positives: m × m windows (any position) whose centre pixel is wire and at least
    ``pos_coverage`` of whose pixels are wire (the paper crops patches inside the wire);
    negatives: windows with no wire pixel. Up to ``n_pos`` / ``n_neg`` of each, drawn without
    replacement with ``rng``. Returns (boxes (K, 2) int64, labels (K,) int8).
    """
    rng = np.random.default_rng(rng)
    mk = np.asarray(mask)
    if mk.ndim == 3:
        mk = mk[..., 0]
    if mk.ndim != 2:
        raise DetectorError(f"mask must be (H, W), got shape {mk.shape}")
    m = check_int("m", m, 2)
    h, w = mk.shape
    if h < m or w < m:
        raise DetectorError(f"mask {h}x{w} is smaller than one {m}x{m} patch")
    on = (mk > 0).astype(np.int32)
    ii = np.zeros((h + 1, w + 1), dtype=np.int64)
    ii[1:, 1:] = on.cumsum(0).cumsum(1)
    cov = ii[m:, m:] - ii[:-m, m:] - ii[m:, :-m] + ii[:-m, :-m]  # (h-m+1, w-m+1)
    c = (m - 1) // 2
    centre_on = on[c : c + h - m + 1, c : c + w - m + 1] > 0
    pos = np.flatnonzero((cov >= pos_coverage * m * m) & centre_on)
    neg = np.flatnonzero(cov == 0)
    pick_p = rng.choice(pos, size=min(n_pos, pos.size), replace=False) if pos.size else pos
    pick_n = rng.choice(neg, size=min(n_neg, neg.size), replace=False) if neg.size else neg
    flat = np.concatenate([pick_p, pick_n])
    boxes = np.stack(np.divmod(flat, w - m + 1), axis=1).astype(np.int64)
    labels = np.concatenate([np.ones(pick_p.size), -np.ones(pick_n.size)]).astype(np.int8)
    return boxes, labels


def _frame_accuracy(records, found_of) -> np.ndarray | None:
    """Frame accuracy (mean over the records, the last axis) of the no-wire rule
    ``found_of(n_positives, n_inliers)`` (arrays over the records, broadcast against the
    rule's candidates) on ``records`` as :func:`choose_thresholds` takes them; None when there
    are none."""
    recs = list(records)
    if not recs:
        return None
    npos = np.array([r["n_positives"] for r in recs], dtype=np.float64)
    nin = np.array([r["n_inliers"] for r in recs], dtype=np.float64)
    ok = np.array([bool(r["fit_ok"]) for r in recs])
    has = np.array([bool(r["has_wire"]) for r in recs])
    found = found_of(npos, nin)
    return np.where(has, found & ok, ~found).mean(axis=-1)


def _middle_best(acc: np.ndarray) -> tuple:
    """The index of the middle one (in candidate order) of the most accurate candidates: ties
    go away from the edges of the plateau."""
    best = np.argwhere(acc == acc.max())
    return tuple(best[len(best) // 2])


def choose_thresholds(records, candidates=THRESHOLD_CANDIDATES) -> tuple[int, int, float]:
    """Pick (min_positives, min_inliers) that maximise frame accuracy on ``records``.

    Each record: ``n_positives``, ``n_inliers``, ``fit_ok`` (the line fitted without thresholds
    is within tolerance of the truth) and ``has_wire``. Ties go to the median of the best
    pairs (in candidate order), away from the edges of the plateau. Returns (a, b, accuracy).
    """
    cand = np.asarray(candidates)
    acc = _frame_accuracy(records, lambda npos, nin: (npos >= cand[:, None, None])
                          & (nin >= cand[None, :, None]))
    if acc is None:
        return 4, 4, float("nan")
    ia, ib = _middle_best(acc)
    return int(cand[ia]), int(cand[ib]), float(acc.max())


def choose_share(records, candidates=SHARE_CANDIDATES,
                 min_patches: int = MIN_LINE_PATCHES) -> tuple[float, float]:
    """Pick ``min_share`` that maximises frame accuracy on ``records`` (as for
    :func:`choose_thresholds`) when a frame needs ``min_patches`` positives and inliers and a
    line holding that share of its positives.  Ties go to the median of the best shares.
    Returns (share, accuracy)."""
    q = np.asarray(candidates, dtype=np.float64)[:, None]
    acc = _frame_accuracy(records, lambda npos, nin: (npos >= min_patches)
                          & (nin >= min_patches) & (nin >= q * npos))
    if acc is None:
        return 0.0, float("nan")
    (i,) = _middle_best(acc)
    return float(q[i, 0]), float(acc[i])


def train(
    samples: Iterable,
    *,
    beta: float = 0.2,
    filter: str = "adaptive",  # noqa: A002 - the paper's / CLI's name
    m: int = 12,
    P: int = 16,
    R: float = 2.0,
    C: float | None = None,
    gamma: float | None = None,
    grid_search: bool = False,
    scaler: str = "none",
    ransac_threshold_px: float | None = None,
    ransac_iterations: int | None = None,
    per_image: int | None = None,
    mining_rounds: int = 0,
    mine_per_image: int = 10,
    balance_classes: bool = True,
    band_centre: bool = True,
    rng=None,
) -> Detector:
    """Fit an AHSL detector; see the module docstring for ``samples``.

    Defaults (C, γ) = the paper's (2.0, 45.2); ``grid_search`` tunes them by cross-validation.
    ``ransac_threshold_px``: RANSAC's inlier distance; by default the one of
    ``RANSAC_BAND_STRIDES`` × the stride s = round(0.75 m) that is most accurate on the frames
    with truth (one stride when none has truth).

    ``per_image``: when given, each sample's boxes are a labelled *pool* (labels +1, −1, or 0
    for "leave out"); the first fit uses at most ``per_image`` of them per image (up to a
    third positives, drawn with ``rng``).  ``mining_rounds`` then adds, per round and image, up
    to ``mine_per_image`` pool negatives that the current SVM scores highest (hard negatives,
    the bootstrapping of Dalal and Triggs) and refits with the same (C, γ).  Without
    ``per_image`` every box is used as given and nothing is mined.
    ``band_centre``: RANSAC's line placed on the wire's centre (:class:`Params`); the inlier
    distance and the share are chosen with it, on the grey frames.
    """
    rng = np.random.default_rng(rng)
    mining_rounds = check_int("mining_rounds", mining_rounds, 0)
    base = Params(filter=filter, beta=float(beta), m=m, P=P, R=float(R),
                  band_centre=bool(band_centre))
    pools, prepared = [], []
    n_images = 0
    for gray, boxes, labels, truth in iter_samples(samples, m):
        filt, _ = _homomorphic(gray, filter)
        codes = _lbp_codes(filt, P, float(R))
        n_images += 1
        if len(boxes):
            pools.append((patch_features(filt, codes, boxes, m, P, float(beta)), labels))
        if truth is not None:
            prepared.append((gray, truth))
    if not pools:
        raise DetectorError("no training patches: pass samples with at least one box each")
    if per_image is None:
        chosen = [np.ones(len(y), dtype=bool) for _, y in pools]
    else:
        per_image = check_int("per_image", per_image, 2)
        chosen = [initial_subset(y, per_image, rng) for _, y in pools]

    def stack():
        X = np.concatenate([f[c] for (f, _), c in zip(pools, chosen, strict=True)])
        y = np.concatenate([lab[c] for (_, lab), c in zip(pools, chosen, strict=True)])
        return X, y

    X, y = stack()
    weights = np.array([beta] * 3 + [1.0 - beta] * (P + 2))
    decision, summary = fit_svm(
        X, y, C=C, gamma=gamma, grid_search=grid_search, scaler=scaler, rng=rng,
        column_weights=weights, balance_classes=balance_classes,
    )
    mined = 0
    for _ in range(mining_rounds if per_image is not None else 0):
        added = 0
        for (feats, lab), c in zip(pools, chosen, strict=True):
            free = np.flatnonzero((lab == -1) & ~c)
            if not free.size:
                continue
            score = decision.decision(feats[free])
            hard = free[np.argsort(-score)[:mine_per_image]]
            hard = hard[decision.decision(feats[hard]) > -1.0]  # inside or near the margin
            c[hard] = True
            added += hard.size
        if not added:
            break
        mined += added
        X, y = stack()
        decision, refit = fit_svm(X, y, C=summary["C"], gamma=summary["gamma"], scaler=scaler,
                                  rng=rng, column_weights=weights,
                                  balance_classes=balance_classes)
        summary.update({k: v for k, v in refit.items() if k not in ("cv_accuracy", "grid")})
    summary["hard_negatives"] = mined
    params = Params(
        **{
            **base.to_json(),
            "C": summary["C"],
            "gamma": summary["gamma"],
            "scaler": scaler,
            "ransac_threshold_px": float(
                stride(m) if ransac_threshold_px is None else ransac_threshold_px
            ),
            "ransac_iterations": ransac_iterations,
            "class_weight_pos": summary["class_weight_pos"],
        }
    )
    summary["n_images"] = n_images
    det = Detector(decision, params, summary)
    if prepared:
        bands = ([float(ransac_threshold_px)] if ransac_threshold_px is not None
                 else [k * stride(m) for k in RANSAC_BAND_STRIDES])
        t, share, acc, by_band = _select_line_step(det, prepared, bands)
        det = det.with_params(ransac_threshold_px=t, min_positives=MIN_LINE_PATCHES,
                              min_inliers=MIN_LINE_PATCHES, min_share=share)
        det.training.update(
            threshold_frames=len(prepared),
            threshold_train_accuracy=acc,
            min_positives=MIN_LINE_PATCHES,
            min_inliers=MIN_LINE_PATCHES,
            min_share=share,
            ransac_threshold_px=t,
            ransac_threshold_train_accuracy=by_band,
        )
    return det


def iter_samples(samples: Iterable, m: int):
    """Validated training samples: ``(grey uint8 image, boxes, labels, truth or None)`` with
    the boxes labelled 0 (ambiguous) left out; DetectorError names the bad sample."""
    for k, sample in enumerate(samples):
        if not isinstance(sample, tuple | list) or len(sample) not in (3, 4):
            raise DetectorError(
                f"sample {k} must be (image, boxes, labels) or (image, boxes, labels, truth)"
            )
        image, boxes, labels = sample[:3]
        truth = sample[3] if len(sample) == 4 else None
        gray = as_gray_uint8(image, name=f"sample {k} image", min_side=m)
        boxes = check_boxes(boxes, gray.shape, m)
        labels = np.asarray(labels).reshape(-1).astype(np.int64)
        if labels.shape[0] != boxes.shape[0]:
            raise DetectorError(f"sample {k}: {len(boxes)} boxes but {labels.shape[0]} labels")
        if truth is not None and (not isinstance(truth, Mapping) or any(
            key not in truth for key in ("has_wire", "theta_deg", "lambda_px")
        )):
            raise DetectorError(
                f"sample {k}: truth must be a mapping with has_wire, theta_deg, lambda_px"
            )
        keep = labels != 0
        yield gray, boxes[keep], labels[keep], truth


def initial_subset(labels: np.ndarray, per_image: int, rng: np.random.Generator) -> np.ndarray:
    """At most ``per_image`` pool entries: up to a third positives, the rest negatives."""
    pos = np.flatnonzero(labels == 1)
    neg = np.flatnonzero(labels == -1)
    n_pos = min(pos.size, max(1, round(per_image / 3)))
    n_neg = min(neg.size, per_image - n_pos)
    out = np.zeros(labels.size, dtype=bool)
    out[rng.choice(pos, n_pos, replace=False)] = True
    out[rng.choice(neg, n_neg, replace=False)] = True
    return out


def _select_line_step(det: Detector, prepared, bands) -> tuple[float, float, float, dict]:
    """(inlier distance, min_share, accuracy, {distance: accuracy}): for each RANSAC inlier
    distance in ``bands`` the share (:func:`choose_share`) that maximises the frame accuracy
    on ``prepared`` (the SVM's decisions computed once a frame); the most accurate distance
    wins (ties: the middle one of the tied distances, as :func:`choose_thresholds` does)."""
    records = {t: [] for t in bands}
    loose = {t: det.with_params(ransac_threshold_px=t, min_positives=2, min_inliers=2)
             for t in bands}
    for gray, truth in prepared:
        boxes, dec, shape, c = det.patch_decisions(gray)
        ignore = resolve_ignore(None, shape)
        for t in bands:
            d = loose[t].detection_from_decisions(boxes, dec, shape, c, ignore=ignore,
                                                  image=gray)
            records[t].append(
                {
                    "n_positives": d.n_positives,
                    "n_inliers": d.n_inliers,
                    "fit_ok": d.found and is_correct(True, d.theta_deg, d.lambda_px,
                                                     {**truth, "has_wire": 1}),
                    "has_wire": bool(int(truth["has_wire"])),
                }
            )  # fmt: skip
    chosen = {t: choose_share(records[t]) for t in bands}
    (i,) = _middle_best(np.array([chosen[t][1] for t in bands]))
    best = bands[i]
    share, acc = chosen[best]
    return float(best), share, acc, {f"{t:g}": round(chosen[t][1], 4) for t in bands}
