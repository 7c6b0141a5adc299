"""Band-aware line step: the wire's centre line from its band of patches (and its edges).

A ground wire 12 to 37 px wide is a *band* in the image, wider than one 12 × 12 patch: a patch
classifier fires on a strip of patches one to four patches across (a perfect one on the
patches inside the wire, a texture classifier often on its two edge strips), and RANSAC with
a band of one stride (9 px) takes one of those strips, up to half a wire width off the centre
and, on a short band, some degrees off in angle.  This module fits the band instead; it takes
the positive patch centres (optionally with scores) and, optionally, the image:

1. **Seeds** (:func:`_seed_lines`): a weighted, vectorised RANSAC over pairs of centres with a
   one-stride band (adaptive eq. 17 iteration count); the best few distinct lines are kept.
2. **Band** (:func:`_grow_band`): around each seed, the centres within ``max_half_width_px``
   whose offsets across the line form one contiguous group (gaps ≤ ``gap_px``): the patches
   across the whole wire (or both edge strips).
3. **Centre** (:func:`_centre_line`): the band is cut into slices along the line; each slice
   gives the mid-point of its patches' extent across; slices cut by the image border or the
   ``ignore`` mask are left out when the complete ones span most of the band; a robust
   weighted line through the mid-points is the centre line.  Growth and centring alternate
   (``centre_iterations``).  The band's two edge lines (symmetric about the centre line,
   allowed to converge slowly with perspective, ``max_divergence``) come out too.
4. **Runs** (:func:`_consistent_runs`): runs of the band along the line separated by more
   than ``run_gap_px`` (an occluded wire, or a collinear edge of something else beyond it)
   are kept only when they agree with the strongest run.
5. **Edges** (:func:`refine_with_edges`, when an image is given): the image is resampled into
   a strip straightened along the band (``cv2.remap``, colour channels kept), averaged over
   chunks along it into intensity profiles, and a box *step* filter across gives each
   chunk's edge strength; summed over the chunks along lines of small slope (a Hough
   transform over (offset, slope) near each of the band's edge lines: the strand texture's
   steps cancel, a silhouette's add up), the strongest line near each band edge is that
   silhouette.  A side without a visible edge (the wire against a background of its own
   brightness) falls back to the band's edge.  The centre line is the mid-line of the two.
6. **Hypotheses** (:func:`band_hypotheses`): every distinct seed's band (and, optionally,
   the two sides of a wide band split at its widest gap: the wire and a structure beside
   it) with its evidence (:class:`BandFit`): patch count and weight, length, *coverage* (the
   share of the line's visible run — inside the image and off the ``ignore`` mask — that
   holds band patches: relative, so it does not depend on how many patches a classifier
   fires), edge contrast, balance and width.  :func:`fit_band` takes the one with the most
   patch support; :func:`detection_from_band` turns it into a :class:`detector.Detection`
   with a classifier-independent no-wire rule (coverage, length, inliers), or a caller's
   ``decide`` (e.g. a learned frame-level model on :func:`band_evidence_vector`).

Everything is pure numpy / OpenCV on arrays and deterministic given the ``rng``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from conventions import NO_WIRE_LAMBDA_PX

from .detection import Detection
from .line import line_endpoints, ransac_iterations, theta_lambda_from_line
from .patches import points_on_mask

__all__ = ["BandParams", "BandFit", "fit_band", "refine_with_edges", "detection_from_band",
           "band_evidence_vector", "centre_on_band", "EVIDENCE_NAMES"]


@dataclass(frozen=True)
class BandParams:
    """Knobs of the band step (pixels unless noted); the defaults suit 12 × 12 patches at
    stride 9 on 320 × 240 frames and wires 10 to 40 px wide.

    Band: ``seed_threshold_px`` (RANSAC band half-width of the seeds), ``max_half_width_px``
    (farthest centre from the line that can belong to the band), ``gap_px`` (largest gap
    between neighbouring offsets inside one band), ``slice_px`` (slice length for the centre
    fit), ``max_divergence`` (|d half-width / dt| of the band's edges), ``max_turn`` (largest
    slope correction per centring step), ``n_seeds``, ``centre_iterations``,
    ``max_iterations`` (RANSAC).  Runs: ``run_gap_px`` (0 disables), ``run_tol_px``,
    ``run_tol_slope``.  Hypotheses: ``dup_angle_deg`` / ``dup_offset_px`` (near-duplicates
    dropped), ``split_min_extent_px`` (wide bands also split; 0 disables), ``split_gap_px``.
    Edges: ``edge_min_width_px`` / ``edge_max_width_px`` (plausible wire widths),
    ``edge_chunk_px`` (chunk length), ``edge_step_px`` (half-width of the step filter),
    ``edge_outside_px`` / ``edge_inside_px`` (search window outside / inside each band edge:
    patches inside the wire leave the silhouette just outside the band; a classifier that
    fires on the edge strips wants a wider inside window, e.g. 8 / 10),
    ``edge_max_slope`` / ``edge_slope_reach_px`` / ``edge_slope_step`` (slope search: at
    least ±``edge_max_slope``, wider for short bands), ``edge_balance`` (weaker/stronger edge
    below which the weaker side falls back to the band, by ``edge_band_margin_px``, with
    the found edge's slope when ``edge_one_side_slope``),
    ``edge_min_contrast`` (grey levels), ``edge_min_chunks`` (chunks that must agree: with
    6 px chunks and 2 of them, a piece of wire 12 px long at a corner of the image or beside
    the gripper is refined from its silhouettes too, and its slope search reaches
    ±``edge_slope_reach_px`` at the strip's ends, since 4 to 20 patch centres give its
    direction only to some degrees), ``edge_max_shift_px`` (unused
    by the step search; kept for the model files' parameter sets), ``edge_texture_weight``
    (a high-pass energy channel in the strip; 0: off).  No wire: ``min_inliers``,
    ``min_length_px``, ``min_coverage``, ``max_abs_theta_deg`` ((nearly) horizontal lines).
    """

    seed_threshold_px: float = 9.0
    max_half_width_px: float = 26.0
    gap_px: float = 12.0
    slice_px: float = 18.0
    max_divergence: float = 0.03
    max_turn: float = 1.0
    dup_angle_deg: float = 2.0
    split_min_extent_px: float = 0.0
    split_gap_px: float = 5.0
    dup_offset_px: float = 4.0
    run_gap_px: float = 20.0
    run_tol_px: float = 4.0
    run_tol_slope: float = 0.035
    n_seeds: int = 3
    centre_iterations: int = 1
    max_iterations: int = 400
    edge_min_width_px: float = 8.0
    edge_max_width_px: float = 48.0
    edge_chunk_px: float = 6.0
    edge_max_shift_px: float = 9.0
    edge_min_chunks: int = 2
    edge_outside_px: float = 8.0
    edge_inside_px: float = 2.0
    edge_balance: float = 0.3
    edge_max_slope: float = 0.05
    edge_slope_reach_px: float = 10.0
    edge_step_px: int = 4
    edge_texture_weight: float = 0.0
    edge_slope_step: float = 0.01
    edge_band_margin_px: float = 2.0
    edge_min_contrast: float = 3.0
    edge_one_side_slope: bool = True
    min_inliers: int = 3
    min_length_px: float = 20.0
    min_coverage: float = 0.1
    max_abs_theta_deg: float = 89.0


@dataclass(frozen=True)
class BandFit:
    """Result of :func:`fit_band`; falsy when no band was found.

    ``point`` (u, v) on the centre line, unit ``direction`` (du, dv) with dv ≥ 0; ``inliers``
    (K,) bool over the centres passed in (after the ``ignore`` mask: see ``kept``);
    ``kept`` (K,) bool, the centres not on the ignore mask.  Evidence: ``n_inliers``,
    ``weight`` (summed weights of the inliers), ``half_extent_px`` (half the band's extent
    across), ``length_px`` (extent along), ``coverage`` (share of the visible run of the line
    covered by band patches), ``edge_ok`` (the edge refinement was used), ``edge_chunks``
    (chunks that agreed), ``edge_contrast`` (median summed step of the agreeing chunks, grey
    levels per pixel), ``edge_width_px`` (median edge separation), ``edge_resid_px``
    (median |chunk mid-point − line|), ``visible_px`` (length of the line's visible run).
    """

    ok: bool
    point: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    direction: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    inliers: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    kept: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    weight: float = 0.0
    half_extent_px: float = 0.0
    length_px: float = 0.0
    coverage: float = 0.0
    visible_px: float = 0.0
    edge_ok: bool = False
    edge_chunks: int = 0
    edge_contrast: float = 0.0
    edge_width_px: float = float("nan")
    edge_resid_px: float = float("nan")
    edge_sides: int = 0
    edge_balance: float = 0.0
    n_candidates: int = 0
    band_edges: tuple | None = None
    edge_lines: tuple | None = None

    def __bool__(self) -> bool:
        return self.ok

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())


EVIDENCE_NAMES = (
    "n_inliers", "log_weight", "mean_weight", "coverage", "length_frac", "half_extent_px",
    "edge_ok", "edge_chunks_frac", "log_edge_contrast", "edge_width_px", "edge_resid_px",
    "inlier_share", "abs_theta_deg",
)  # fmt: skip


def band_evidence_vector(fit: BandFit, n_positives: int, shape) -> np.ndarray:
    """The frame-level evidence of a band as a fixed-length float vector (``EVIDENCE_NAMES``);
    all zeros for a failed fit.  Used by learned no-wire decisions."""
    if not fit:
        return np.zeros(len(EVIDENCE_NAMES))
    diag = float(math.hypot(*shape))
    th = abs(math.degrees(math.atan2(-fit.direction[0], fit.direction[1])))
    n_chunks_possible = max(1.0, fit.visible_px / 16.0)
    return np.array([
        fit.n_inliers,
        math.log1p(fit.weight),
        fit.weight / max(1, fit.n_inliers),
        fit.coverage,
        fit.length_px / diag,
        fit.half_extent_px,
        float(fit.edge_ok),
        min(1.0, fit.edge_chunks / n_chunks_possible),
        math.log1p(fit.edge_contrast),
        fit.edge_width_px if np.isfinite(fit.edge_width_px) else 0.0,
        fit.edge_resid_px if np.isfinite(fit.edge_resid_px) else 10.0,
        fit.n_inliers / max(1, n_positives),
        th,
    ])


# --------------------------------------------------------------------------- helpers
# The band step works on arrays of a few to a few dozen elements, where the fixed cost of a
# numpy call dominates; the helpers below give exactly the values of ``np.ptp``,
# ``np.median``, ``np.average(weights=)`` and ``np.clip`` (same operations in the same order)
# without their argument handling.
def _ptp(x: np.ndarray) -> float:
    """``np.ptp`` of a non-empty 1-D array."""
    return float(x.max() - x.min())


def _median(x: np.ndarray) -> float:
    """``np.median`` of a non-empty 1-D float array without NaNs: the middle element of the
    sorted values, or the mean of the two middle ones."""
    s = np.sort(x)
    k = len(s) // 2
    if len(s) % 2:
        return float(s[k])
    return float((s[k - 1] + s[k]) / 2.0)


def _average(y: np.ndarray, w: np.ndarray) -> float:
    """``np.average(y, weights=w)``: Σ y·w / Σ w (numpy's own summation)."""
    return float((y * w).sum() / w.sum())


def _clip(x: float, lo: float, hi: float) -> float:
    """``np.clip`` of a (non-NaN) scalar."""
    return min(max(x, lo), hi)


def _normal(direction: np.ndarray) -> np.ndarray:
    return np.array([-direction[1], direction[0]])


def _canon(direction: np.ndarray) -> np.ndarray:
    d = np.asarray(direction, dtype=np.float64)
    d = d / math.hypot(d[0], d[1])
    if d[1] < 0 or (d[1] == 0 and d[0] < 0):
        d = -d
    return d


def _seed_lines(pts: np.ndarray, w: np.ndarray, p: BandParams, rng) -> list[tuple]:
    """Up to ``n_seeds`` distinct (point, direction) RANSAC hypotheses, best weighted support
    first (support: summed weight of the centres within ``seed_threshold_px``)."""
    k = len(pts)
    n_iter = ransac_iterations()
    done = 0
    best_scores = np.zeros(0)
    best_lines = np.zeros((0, 3))  # (nx, ny, offset)
    for _ in range(8):
        i = rng.integers(0, k, size=n_iter)
        j = rng.integers(0, k - 1, size=n_iter)
        j = j + (j >= i)
        done += n_iter
        d = pts[j] - pts[i]
        norm = np.hypot(d[:, 0], d[:, 1])
        good = norm > 0
        if np.any(good):
            i, d, norm = i[good], d[good], norm[good]
            nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / norm[:, None]
            offs = np.einsum("tk,tk->t", nrm, pts[i])
            dist = np.abs(pts @ nrm.T - offs[None, :])
            score = (np.where(dist <= p.seed_threshold_px, w[:, None], 0.0)).sum(axis=0)
            score -= 1e-3 * np.where(dist <= p.seed_threshold_px, dist, 0.0).sum(axis=0)
            best_scores = np.concatenate([best_scores, score])
            best_lines = np.concatenate([best_lines, np.column_stack([nrm, offs])])
            keep = np.argsort(-best_scores)[: 64]
            best_scores, best_lines = best_scores[keep], best_lines[keep]
        if not len(best_scores):
            continue
        inl = np.abs(pts @ best_lines[0, :2] - best_lines[0, 2]) <= p.seed_threshold_px
        eps = max(inl.sum() / k, 1e-3)
        need = min(p.max_iterations, ransac_iterations(eps=min(eps, 0.999)))
        if need <= done:
            break
        n_iter = need - done
    seeds: list[tuple] = []
    for s, (nx, ny, off) in zip(best_scores, best_lines, strict=True):
        direction = _canon(np.array([ny, -nx]))
        point = np.array([nx, ny]) * off
        dup = False
        for _, q, dq in seeds:
            ang = math.degrees(math.acos(min(1.0, abs(float(dq @ direction)))))
            if ang < 6.0 and abs(float((point - q) @ _normal(dq))) < 2 * p.max_half_width_px:
                dup = True
                break
        if not dup:
            seeds.append((float(s), point, direction))
        if len(seeds) >= p.n_seeds:
            break
    return seeds


def _grow_band(pts, point, direction, p: BandParams) -> np.ndarray:
    """Bool mask of the centres in the contiguous band of offsets around the line."""
    off = (pts - point) @ _normal(direction)
    cand = np.abs(off) <= p.max_half_width_px
    if not np.any(cand):
        return cand
    # contiguous group of offsets containing (or nearest to) 0
    o = np.sort(off[cand])
    start = int(np.argmin(np.abs(o)))
    # the group reaches from the last gap > gap_px below ``start`` to the first one above
    breaks = np.flatnonzero(o[1:] - o[:-1] > p.gap_px)  # gap between o[b] and o[b + 1]
    k = int(np.searchsorted(breaks, start))
    lo = int(breaks[k - 1]) + 1 if k > 0 else 0
    hi = int(breaks[k]) if k < len(breaks) else len(o) - 1
    return cand & (off >= o[lo] - 1e-9) & (off <= o[hi] + 1e-9)


def _slices(pts, w, band, point, direction, p: BandParams, shape, ignore, m: float):
    """Per slice along the band: (t mean, lo, hi, weight, complete) arrays.

    ``lo``/``hi`` are the smallest / largest offsets of the slice's patch centres across the
    line; a slice is *complete* when its cross-section widened by one patch on each side lies
    inside the image and off the ``ignore`` mask (a slice cut by the border or the robot's own
    parts holds part of the band only, and its mid-point is biased)."""
    d = pts[band] - point
    qw = w[band]
    n = _normal(direction)
    t = d @ direction
    o = d @ n
    s = ((t - t.min()) / p.slice_px).astype(np.int64)  # t - t.min() >= 0: truncation = floor
    ns = int(s.max()) + 1
    lo = np.full(ns, np.inf)
    hi = np.full(ns, -np.inf)
    np.minimum.at(lo, s, o)
    np.maximum.at(hi, s, o)
    tw = np.bincount(s, weights=qw * t, minlength=ns)
    ww = np.bincount(s, weights=qw, minlength=ns)
    used = np.bincount(s, minlength=ns) > 0
    if not used.all():
        tw, lo, hi, ww = tw[used], lo[used], hi[used], ww[used]
    ts = tw / np.maximum(ww, 1e-12)
    h, wd = shape
    # the cross-section widened by one patch, at the slice's middle and one patch either way
    dt = np.array([-m, 0.0, m])
    tq = (ts[None, :, None] + dt[None, None, :])  # (1, ns, 3)
    oq = np.empty((2, len(lo), 1))  # (2, ns, 1)
    np.subtract(lo, m, out=oq[0, :, 0])
    np.add(hi, m, out=oq[1, :, 0])
    u = point[0] + tq * direction[0] + oq * n[0]
    v = point[1] + tq * direction[1] + oq * n[1]
    inside = (u >= 0) & (u <= wd - 1) & (v >= 0) & (v <= h - 1)
    if ignore is not None:
        ui = np.minimum(np.maximum(np.rint(u).astype(np.int64), 0), wd - 1)
        vi = np.minimum(np.maximum(np.rint(v).astype(np.int64), 0), h - 1)
        inside &= ~ignore[vi, ui]
    complete = inside.all(axis=(0, 2))
    return ts, lo, hi, ww, complete


def _robust_wls(x, y, w):
    """y = a + b x by weighted least squares with one round of outlier rejection."""
    if len(x) < 2 or _ptp(x) < 1e-6:
        return _average(y, w), 0.0
    a, b = _wls_line(x, y, w)
    ares = np.abs(y - (a + b * x))
    mad = _median(ares) + 1.0
    good = ares <= 3.0 * mad + 2.0
    if good.all():  # nothing rejected: the same fit
        return a, b
    if np.count_nonzero(good) >= 2:
        xg = x[good]
        if _ptp(xg) > 1e-6:
            a, b = _wls_line(xg, y[good], w[good])
    return a, b


def _centre_line(pts, w, band, point, direction, p: BandParams, shape, ignore, m):
    """(point, direction, (l0, l1, h0, h1)) of the band's centre line through the mid-points
    of its (complete) slices, and the band's two edge lines lo(t) = l0 + l1 t,
    hi(t) = h0 + h1 t in the new line's frame (t from the new point)."""
    if band.sum() < 2:
        return point, direction, None
    ts, lo, hi, ww, complete = _slices(pts, w, band, point, direction, p, shape, ignore, m)
    # complete slices only when they span most of the band (a few close together would
    # make the angle unstable)
    n_complete = int(np.count_nonzero(complete))
    span_all = _ptp(ts) if len(ts) > 1 else 0.0
    span_c = _ptp(ts[complete]) if n_complete > 1 else 0.0
    if span_c >= 0.5 * span_all and n_complete >= 2 and n_complete < len(ts):
        ts, lo, hi, ww = ts[complete], lo[complete], hi[complete], ww[complete]
    a, b = _robust_wls(ts, 0.5 * (lo + hi), ww)
    b = float(_clip(b, -p.max_turn, p.max_turn))
    n = _normal(direction)
    new_dir = _canon(direction + b * n)
    new_point = point + a * n
    # the band's edges, symmetric about the new centre line: the width may change along the
    # wire (perspective) but slowly, |d(half-width)/dt| <= max_divergence
    width = hi - lo
    w0, g2 = _robust_wls(ts, width, ww)
    g = float(_clip(0.5 * g2, -p.max_divergence, p.max_divergence))
    w0 = _average(width - 2 * g * ts, ww)
    return new_point, new_dir, (-0.5 * w0, -g, 0.5 * w0, g)


def centre_on_band(image, centres_uv, inliers, point, direction, *, ignore=None, m: int = 12,
                   params: BandParams | None = None) -> tuple[np.ndarray, np.ndarray, bool]:
    """Place a line fitted to a band of patch centres on the wire's centre line.

    ``centres_uv`` (K, 2) are the positive patch centres, ``inliers`` (K,) bool those of the
    band the line (``point``, unit ``direction``) was fitted to (e.g. by RANSAC).  As the band
    step does for its own bands: the line is centred between the band's two edges (the
    mid-points of its slices, :func:`_centre_line`), then moved onto the mid-line of the
    wire's two silhouette edges in ``image`` ((H, W) grey or (H, W, C) colour) where they are
    found (:func:`refine_with_edges`).  Returns (point, direction, refined from the edges);
    the line comes back as it was when the band has fewer than two patches.
    """
    p = params or BandParams()
    pts = np.asarray(centres_uv, dtype=np.float64).reshape(-1, 2)
    band = np.asarray(inliers, dtype=bool).reshape(-1)
    point = np.asarray(point, dtype=np.float64)
    direction = _canon(np.asarray(direction, dtype=np.float64))
    if band.sum() < 2:
        return point, direction, False
    img = np.asarray(image)
    shape = img.shape[:2]
    point, direction, edges = _centre_line(pts, np.ones(len(pts)), band, point, direction, p,
                                           shape, ignore, m)
    if edges is None:
        return point, direction, False
    tb = (pts[band] - point) @ direction
    r = refine_with_edges(np.ascontiguousarray(img, dtype=np.float32), point, direction, edges,
                          (float(tb.min()) - m / 2, float(tb.max()) + m / 2), p, ignore)
    if not r.get("ok"):
        return point, direction, False
    return r["point"], r["direction"], True


def _wls_line(x, y, w):
    """Weighted least squares y = a + b x (b clipped to a sane slope)."""
    W = float(w.sum())
    mx, my = float(w @ x) / W, float(w @ y) / W
    dx = x - mx
    sxx = float(w @ (dx * dx))
    b = float(w @ (dx * (y - my))) / sxx if sxx > 1e-9 else 0.0
    b = min(0.5, max(-0.5, b))
    return my - b * mx, b


def _visible_run(point, direction, shape, ignore, step: float = 4.0):
    """(t values along the line inside the image and off the ignore mask, all t inside the
    image) sampled every ``step`` px, t measured from ``point`` along ``direction``."""
    h, w = shape
    big = float(h + w)
    t = np.arange(-big, big, step)
    u = point[0] + t * direction[0]
    v = point[1] + t * direction[1]
    inside = (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    t_in = t[inside]
    if ignore is not None and len(t_in):
        ui = np.rint(u[inside]).astype(int)
        vi = np.rint(v[inside]).astype(int)
        vis = ~ignore[vi, ui]
        return t_in[vis], t_in
    return t_in, t_in


def _coverage(pts_band, point, direction, shape, ignore, m: float) -> tuple[float, float, float]:
    """(coverage, band length along, visible run length) of a band on its line."""
    t_vis, _ = _visible_run(point, direction, shape, ignore)
    if len(pts_band) == 0:
        return 0.0, 0.0, len(t_vis) * 4.0
    tb = (pts_band - point) @ direction
    length = _ptp(tb) + m if len(tb) else 0.0
    if not len(t_vis):
        return 0.0, length, 0.0
    tb_sorted = np.sort(tb)
    idx = np.searchsorted(tb_sorted, t_vis)
    last = len(tb_sorted) - 1
    left = np.abs(t_vis - tb_sorted[np.minimum(np.maximum(idx - 1, 0), last)])
    right = np.abs(tb_sorted[np.minimum(idx, last)] - t_vis)
    near = np.minimum(left, right) <= m  # a sample within a patch's reach of a band patch
    return float(near.mean()), length, len(t_vis) * 4.0


# --------------------------------------------------------------------------- edges
def refine_with_edges(image, point, direction, band_edges, t_range, p: BandParams,
                      ignore=None):
    """Refine a band's centre line from the wire's two silhouette edges in ``image``.

    The image is resampled into a strip straightened along the line (rows along, columns
    across, 1 px apart) and averaged over chunks of ``edge_chunk_px`` rows into intensity
    profiles across the band (per colour channel).  Each chunk's *step profile* is the
    difference of the means of the ``edge_step_px`` pixels after and before each offset (a
    box step filter: it answers to sustained changes of level, less to the wire's fine strand
    texture).  For each of the band's two edge lines (``band_edges``: the outermost patch
    centres' offsets as lines lo(t), hi(t), which converge or diverge with perspective), the
    signed steps are summed over the chunks along lines of slope within ``edge_max_slope`` of
    that edge's (a Hough transform over (offset, slope) near the edge: the strand texture's
    steps of both signs cancel, an edge's add up), the colour channels' magnitudes added; the
    edge is the strongest line whose offset at the strip's middle lies within
    ``[lo − edge_outside_px, lo + edge_inside_px]`` (mirrored for hi), refined to a sub-pixel.
    An edge weaker than ``edge_balance`` times the other (a wire whose one side matches its
    background) is replaced by the band's own estimate (lo − ``edge_band_margin_px``, or
    hi + ``edge_band_margin_px``).  The centre line is the mid-line of the two edges.

    Parameters
    ----------
    image : (H, W) or (H, W, C) uint8 or float image.
    point, direction : the band's centre line (u, v) and unit direction.
    band_edges : (l0, l1, h0, h1): the band's edge lines lo(t) = l0 + l1 t and
        hi(t) = h0 + h1 t, offsets along the line's normal, t along it from ``point``.
    t_range : (t0, t1) extent of the band along the line (from ``point``), pixels.
    p : :class:`BandParams`.
    ignore : optional (H, W) bool mask of pixels to disregard.

    Returns
    -------
    dict with ``ok``; when ok also ``point``, ``direction`` (the refined centre line),
    ``chunks`` (chunks with valid steps at the edges), ``n_chunks`` (chunks searched),
    ``contrast`` (the weaker found edge's mean step per chunk, grey levels summed over
    channels), ``balance`` (weaker / stronger edge), ``width`` (edge separation at the strip's
    middle), ``resid`` (|refined − band centre| at the strip's middle), ``sides`` (edges found
    in the image: 1 or 2).
    """

    img = np.asarray(image)
    if img.ndim == 2:
        img = img[..., None]
    h, w, nc = img.shape
    l0, l1, h0, h1 = band_edges
    st = int(p.edge_step_px)
    t0, t1 = t_range
    n_along = int(max(2, math.ceil(t1 - t0)))
    cl = int(p.edge_chunk_px)
    nch = n_along // cl
    if nch < 1:
        return {"ok": False, "chunks": 0}
    n_along = nch * cl
    t0 = 0.5 * (t0 + t1) - 0.5 * n_along
    tc = t0 + (np.arange(nch) + 0.5) * cl
    tm = t0 + 0.5 * n_along
    lo_m, hi_m = l0 + l1 * tm, h0 + h1 * tm
    reach = (abs(l1) + abs(h1) + p.edge_max_slope) * 0.5 * n_along
    lo_o = math.floor(lo_m - p.edge_outside_px - reach) - st - 1
    hi_o = math.ceil(hi_m + p.edge_outside_px + reach) + st + 1
    if hi_o - lo_o < 2 * st - 1:
        # no offset has ``st`` px on both sides: the edge lines cross over (a band whose mean
        # width came out below zero), so there is no cross-section to search
        return {"ok": False, "chunks": 0}
    n = _normal(direction)
    tt = t0 + np.arange(n_along, dtype=np.float64)
    oo = np.arange(lo_o, hi_o + 1, dtype=np.float64)
    n_off = len(oo)
    mapu = (point[0] + tt[:, None] * direction[0] + oo[None, :] * n[0]).astype(np.float32)
    mapv = (point[1] + tt[:, None] * direction[1] + oo[None, :] * n[1]).astype(np.float32)
    src = np.ascontiguousarray(img, dtype=np.float32)
    strip = cv2.remap(src, mapu, mapv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    strip = strip.reshape(n_along, n_off, nc)
    if p.edge_texture_weight > 0:
        # a texture channel: the local high-pass energy (the wire's strands against a smooth
        # sky show an edge where intensity does not)
        grey = strip.mean(axis=2)
        hp = np.abs(grey - cv2.GaussianBlur(grey, (0, 0), 1.5))
        strip = np.concatenate([strip, (p.edge_texture_weight * hp)[..., None]], axis=2)
        nc += 1
    valid = (mapu >= 0) & (mapu <= w - 1) & (mapv >= 0) & (mapv <= h - 1)
    if ignore is not None:
        ui = np.minimum(np.maximum(np.rint(mapu).astype(np.int32), 0), w - 1)
        vi = np.minimum(np.maximum(np.rint(mapv).astype(np.int32), 0), h - 1)
        valid &= ~ignore[vi, ui]
    cnt = valid.reshape(nch, cl, n_off).sum(axis=1)
    prof = (strip * valid[..., None]).reshape(nch, cl, n_off, nc).sum(axis=1)
    prof /= np.maximum(cnt, 1)[..., None]
    full = cnt >= cl  # (nch, n_off): every row of the chunk valid at that offset
    Q = np.zeros((nch, n_off + 1, nc))
    np.cumsum(prof, axis=1, out=Q[:, 1:])
    F = np.zeros((nch, n_off + 1), dtype=np.int64)
    np.cumsum(~full, axis=1, out=F[:, 1:])
    # step at edge index e (between offsets e-1 and e): mean[e, e+st) - mean[e-st, e)
    e = np.arange(st, n_off - st + 1)
    step = (Q[:, e + st] - 2 * Q[:, e] + Q[:, e - st]) / st  # (nch, ne, nc)
    okst = (F[:, e + st] - F[:, e - st]) == 0  # (nch, ne)
    step *= okst[..., None]
    tables = _shear_tables(step, okst)  # shared by the four slope searches below
    edge_pos = oo[e] - 0.5
    # slope search: the range grows as the band gets shorter (its angle is less certain), the
    # step keeps the ends of the strip within a quarter pixel; coarse, then fine
    span = max(float(n_along), 8.0)
    rng_sl = max(p.edge_max_slope, p.edge_slope_reach_px / span)
    fine = 0.5 / span
    found = []
    for base_off, base_slope, sgn in ((lo_m, l1, -1.0), (hi_m, h1, 1.0)):
        rel = sgn * (edge_pos - base_off)  # > 0: outside the band
        win = (rel <= p.edge_outside_px) & (rel >= -p.edge_inside_px)
        if not win.any():
            return {"ok": False, "chunks": 0}
        wi = np.flatnonzero(win)
        cols = np.arange(max(0, wi[0] - 1), min(len(edge_pos), wi[-1] + 2))  # window +- 1
        wcol = win[cols]
        best = None
        centre, half, stp = base_slope, rng_sl, 4 * fine
        for _ in range(2):
            slopes = centre + np.arange(-half, half + 1e-12, stp)
            S, support = _sheared_sum(tables, tc - tm, slopes, cols)  # (ns, ncols)
            Sw = np.where(wcol[None, :], S, -1.0)
            k = int(np.argmax(Sw))
            s_i, j = divmod(k, len(cols))
            best = (Sw, S, support, slopes, s_i, j)
            centre, half, stp = slopes[s_i], 4 * fine, fine
        Sw, S, support, slopes, s_i, j = best
        frac = float(_subpixel(np.maximum(S[s_i], 0)[None, :], np.array([j]))[0])
        cnt_i = int(support[s_i, j])
        found.append([edge_pos[cols[j]] + frac, slopes[s_i], float(S[s_i, j]) / max(1, cnt_i),
                      cnt_i])
    (oa, sa, ma, ca), (ob, sb, mb, cb) = found
    if max(ma, mb) < p.edge_min_contrast:
        return {"ok": False, "chunks": int(max(ca, cb)), "sides": 0}
    sides = 2
    chunks = int(min(ca, cb))
    if min(ma, mb) < p.edge_balance * max(ma, mb):
        sides = 1
        # the weak side falls back to the band's edge at the strip's middle; with
        # ``edge_one_side_slope`` it takes its slope from the found silhouette (mirrored with
        # the band's own convergence), not from the band: a short or cut band's angle is less
        # certain than a long straight silhouette's
        if ma < mb:
            oa, chunks = lo_m - p.edge_band_margin_px, cb
            sa = sb - (h1 - l1) if p.edge_one_side_slope else l1
        else:
            ob, chunks = hi_m + p.edge_band_margin_px, ca
            sb = sa + (h1 - l1) if p.edge_one_side_slope else h1
    if not ob - oa >= p.edge_min_width_px or ob - oa > p.edge_max_width_px:
        return {"ok": False, "chunks": chunks}
    c_mid = 0.5 * (oa + ob)
    b_mid = 0.5 * (sa + sb)
    new_dir = _canon(direction + b_mid * n)
    new_point = point + (c_mid - b_mid * tm) * n
    return {
        "ok": chunks >= p.edge_min_chunks,
        "point": new_point,
        "direction": new_dir,
        "chunks": chunks,
        "n_chunks": int(nch),
        "contrast": float(min(ma, mb) if sides == 2 else max(ma, mb)),
        "balance": float(min(ma, mb) / max(ma, mb, 1e-9)),
        "width": float(ob - oa),
        "resid": float(abs(c_mid - 0.5 * (lo_m + hi_m))),
        "sides": sides,
        "edges": (float(oa), float(sa), float(ob), float(sb), float(tm), float(ma), float(mb)),
    }


def _shear_tables(step: np.ndarray, ok: np.ndarray):
    """The per-strip tables :func:`_sheared_sum` interpolates from, flattened over (chunk,
    edge index) so that one index array gathers them: the steps ``step[c, e]``, their
    differences ``step[c, e + 1] − step[c, e]`` and ``ok[c, e] & ok[c, e + 1]`` (the last
    column of the two pairwise tables is padding, never used)."""
    nch, ne, nc = step.shape
    diff = np.zeros_like(step)
    np.subtract(step[:, 1:], step[:, :-1], out=diff[:, :-1])
    okpair = np.zeros((nch, ne), dtype=bool)
    np.logical_and(ok[:, :-1], ok[:, 1:], out=okpair[:, :-1])
    return (step.reshape(nch * ne, nc), diff.reshape(nch * ne, nc), okpair.reshape(-1),
            nch, ne)


def _sheared_sum(tables, tc: np.ndarray, slopes: np.ndarray, cols: np.ndarray):
    """For each slope s and edge index o in ``cols``: Σ_c |Σ_k step[k](o + s·tc[k])| (linear
    interpolation along the offsets) and the number of chunks with a valid step there
    (``tables``: :func:`_shear_tables` of the step profiles and their validity)."""
    step, diff, okpair, nch, ne = tables
    shift = slopes[:, None] * tc[None, :]  # (ns, nch)
    pos = cols[None, None, :] + shift[:, :, None]  # (ns, nch, ncols)
    i0 = np.floor(pos).astype(np.int64)
    fr = (pos - i0)[..., None]
    inside = (i0 >= 0) & (i0 + 1 < ne)
    np.minimum(np.maximum(i0, 0, out=i0), ne - 2, out=i0)
    i0 += (np.arange(nch) * ne)[None, :, None]  # flat (chunk, edge) index
    vals = step.take(i0, axis=0)
    vals += fr * diff.take(i0, axis=0)  # (ns, nch, ncols, nc)
    good = inside & okpair.take(i0)
    vals *= good[..., None]
    return np.abs(vals.sum(axis=1)).sum(axis=2), good.sum(axis=1)


def _subpixel(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Parabolic sub-pixel offset of the peaks ``a[c, idx[c]]`` (0 at the borders)."""
    n = a.shape[1]
    r = np.arange(a.shape[0])
    i0 = np.maximum(idx - 1, 0)
    i2 = np.minimum(idx + 1, n - 1)
    y0, y1, y2 = a[r, i0], a[r, idx], a[r, i2]
    den = y0 - 2 * y1 + y2
    off = np.where(np.abs(den) > 1e-9, 0.5 * (y0 - y2) / np.where(den == 0, 1, den), 0.0)
    off = np.where((idx > 0) & (idx < n - 1), np.minimum(np.maximum(off, -0.5), 0.5), 0.0)
    return off


# --------------------------------------------------------------------------- the fit
def _consistent_runs(pts, w, band, point, direction, p: BandParams) -> np.ndarray:
    """Keep the band's runs along the line that agree with its strongest run.

    The band's patches are split into runs at gaps longer than ``run_gap_px`` along the line
    (a wire occluded by an obstacle, or a collinear edge of something else beyond it).  The
    run with the most weight is the anchor; another run is kept when its patches' mid-line
    lies within ``run_tol_px`` (plus ``run_tol_slope`` per pixel of distance) of the anchor's
    line, so that a collinear structure a few pixels off cannot tilt the fit."""
    idx = np.flatnonzero(band)
    if len(idx) < 4:
        return band
    t = (pts[idx] - point) @ direction
    o = (pts[idx] - point) @ _normal(direction)
    order = np.argsort(t)
    ts, os_, ws = t[order], o[order], w[idx][order]
    cut = np.flatnonzero(ts[1:] - ts[:-1] > p.run_gap_px) + 1
    if not len(cut):
        return band
    runs = np.split(np.arange(len(ts)), cut)
    wsum = [ws[r].sum() for r in runs]
    a = runs[int(np.argmax(wsum))]
    # the anchor's line in (t, o): mid-line of its extent, by slices
    def midline(r):
        tt, oo, ww = ts[r], os_[r], ws[r]
        sl = np.floor((tt - tt.min()) / p.slice_px).astype(int)
        n = sl.max() + 1
        lo = np.full(n, np.inf)
        hi = np.full(n, -np.inf)
        np.minimum.at(lo, sl, oo)
        np.maximum.at(hi, sl, oo)
        used = np.bincount(sl, minlength=n) > 0
        tm = np.bincount(sl, weights=tt, minlength=n)[used] / np.bincount(sl, minlength=n)[used]
        return tm, 0.5 * (lo[used] + hi[used]), np.bincount(sl, weights=ww, minlength=n)[used]
    tm, mm, wm = midline(a)
    a0, a1 = _robust_wls(tm, mm, wm) if len(tm) >= 2 and _ptp(tm) > 2 * p.slice_px \
        else (_average(mm, wm), 0.0)
    keep = np.zeros(len(ts), dtype=bool)
    keep[a] = True
    t_lo, t_hi = ts[a].min(), ts[a].max()
    for r in runs:
        if r is a:
            continue
        tr, mr, _ = midline(r)
        dist = np.maximum(t_lo - tr, tr - t_hi).clip(0)
        err = np.abs(mr - (a0 + a1 * tr))
        if np.all(err <= p.run_tol_px + p.run_tol_slope * dist):
            keep[r] = True
    out = np.zeros_like(band)
    out[idx[order[keep]]] = True
    return out


def _split_candidates(cands, pts, wts, p: BandParams, shape, ignore, m):
    """Sub-band hypotheses of wide bands: a band wider than ``split_min_extent_px`` whose
    patches' offsets across it leave a gap of at least ``split_gap_px`` may be the wire and
    a structure beside it (a box's edge, another rod); each side of the widest gap becomes a
    hypothesis of its own (the frame-level decision chooses)."""
    out = []
    for c in cands:
        _, point, direction, band, *_ = c
        idx = np.flatnonzero(band)
        off = (pts[idx] - point) @ _normal(direction)
        if len(idx) < 6 or _ptp(off) < p.split_min_extent_px:
            continue
        o = np.sort(off)
        gaps = o[1:] - o[:-1]
        g = int(np.argmax(gaps))
        if gaps[g] < p.split_gap_px:
            continue
        cut = 0.5 * (o[g] + o[g + 1])
        for side in (off < cut, off > cut):
            if side.sum() < 3:
                continue
            sub = np.zeros_like(band)
            sub[idx[side]] = True
            q, dvec, edges = _centre_line(pts, wts, sub, point, direction, p, shape, ignore, m)
            cov, length, vis = _coverage(pts[sub], q, dvec, shape, ignore, m)
            out.append((float(wts[sub].sum()) * (0.5 + cov), q, dvec, sub, cov, length, vis,
                        edges))
    return out


def band_hypotheses(centres_uv, shape, *, weights=None, gray=None, ignore=None, m: int = 12,
                    params: BandParams | None = None, rng=None,
                    n_refine: int | None = None) -> list[BandFit]:
    """Every distinct band hypothesis (one per RANSAC seed), best patch support first.

    Parameters are those of :func:`fit_band`; ``n_refine`` limits the edge refinement (when
    ``gray`` is given) to the best ``n_refine`` hypotheses (None: all).  Each hypothesis'
    ``inliers``/``kept`` index the centres passed in.  The patch support of a band is its
    summed weight times (0.5 + coverage).
    """
    p = params or BandParams()
    rng = np.random.default_rng(0 if rng is None else rng)
    pts_all = np.asarray(centres_uv, dtype=np.float64).reshape(-1, 2)
    kall = len(pts_all)
    wts_all = np.ones(kall) if weights is None else np.asarray(weights, np.float64).reshape(-1)
    kept = np.ones(kall, dtype=bool)
    if ignore is not None and kall:
        ignore = np.asarray(ignore, dtype=bool)
        kept = ~points_on_mask(ignore, pts_all, shape)
    pts, wts = pts_all[kept], np.maximum(wts_all[kept], 1e-6)
    if len(pts) < 2:
        return []
    cands = []
    for _, point, direction in _seed_lines(pts, wts, p, rng):
        band = _grow_band(pts, point, direction, p)
        if band.sum() < 2:
            continue
        for _ in range(p.centre_iterations):
            point, direction, edges = _centre_line(pts, wts, band, point, direction, p,
                                                   shape, ignore, m)
            band2 = _grow_band(pts, point, direction, p)
            if band2.sum() < 2:
                break
            band = band2
        if p.run_gap_px > 0:
            band2 = _consistent_runs(pts, wts, band, point, direction, p)
            if band2.sum() >= 2 and band2.sum() < band.sum():
                band = band2
        point, direction, edges = _centre_line(pts, wts, band, point, direction, p, shape,
                                               ignore, m)
        cov, length, vis = _coverage(pts[band], point, direction, shape, ignore, m)
        score = float(wts[band].sum()) * (0.5 + cov)
        cands.append((score, point, direction, band, cov, length, vis, edges))
    if p.split_min_extent_px > 0:
        cands += _split_candidates(cands, pts, wts, p, shape, ignore, m)
    cands.sort(key=lambda c: -c[0])
    # near-duplicates (seeds that grew into the same band) are dropped: a hypothesis is new
    # when its line differs from every better one by more than dup_angle_deg or dup_offset_px
    # (at the better one's band middle)
    uniq, mids = [], []
    for c in cands:
        dup = False
        for u, q in zip(uniq, mids, strict=True):
            ang = math.degrees(math.acos(min(1.0, abs(float(c[2] @ u[2])))))
            off = abs(float((q - c[1]) @ _normal(c[2])))
            if ang <= p.dup_angle_deg and off <= p.dup_offset_px:
                dup = True
                break
        if not dup:
            uniq.append(c)
            mids.append(c[1] + float(np.mean((pts[c[3]] - c[1]) @ c[2])) * c[2])
    cands = uniq
    if gray is not None:
        # converted once here rather than in every refine_with_edges call (same values)
        gray = np.ascontiguousarray(gray, dtype=np.float32)
    out = []
    for k, (_, point, direction, band, cov, length, vis, edges) in enumerate(cands):
        off = (pts[band] - point) @ _normal(direction)
        half_extent = float(max(abs(off.min()), abs(off.max())))
        tb = (pts[band] - point) @ direction
        extra = {}
        if gray is not None and edges is not None and (n_refine is None or k < n_refine):
            r = refine_with_edges(gray, point, direction, edges,
                                  (float(tb.min()) - m / 2, float(tb.max()) + m / 2), p,
                                  ignore)
            if r.get("ok"):
                point, direction = r["point"], r["direction"]
                extra = dict(edge_ok=True, edge_chunks=r["chunks"], edge_contrast=r["contrast"],
                             edge_width_px=r["width"], edge_resid_px=r["resid"],
                             edge_sides=r["sides"], edge_balance=r["balance"],
                             edge_lines=r["edges"])
            else:
                extra = dict(edge_chunks=int(r.get("chunks", 0)))
        inl = np.zeros(kall, dtype=bool)
        inl[np.flatnonzero(kept)[band]] = True
        out.append(BandFit(True, point=point, direction=_canon(direction), inliers=inl,
                           kept=kept, weight=float(wts[band].sum()),
                           half_extent_px=half_extent, length_px=length, coverage=cov,
                           visible_px=vis, n_candidates=len(pts), band_edges=edges, **extra))
    return out


def fit_band(centres_uv, shape, *, weights=None, gray=None, ignore=None, m: int = 12,
             params: BandParams | None = None, rng=None) -> BandFit:
    """Fit the wire's band to positive patch centres; see the module docstring.

    Parameters
    ----------
    centres_uv : (K, 2) centres (u, v) of the patches called wire.
    shape : (H, W) of the image.
    weights : optional (K,) non-negative scores (e.g. classifier probabilities); default 1.
    gray : optional (H, W) grey (or colour) image for the edge refinement.
    ignore : optional (H, W) bool mask of pixels to disregard (centres on it are dropped, the
        line's visible run and the edge search skip it).
    m : patch side (pixels).
    params : :class:`BandParams`.
    rng : anything ``np.random.default_rng`` takes (default 0): seeds RANSAC.

    Returns
    -------
    :class:`BandFit`: the hypothesis with the most patch support (falsy when there is none).
    """
    hyps = band_hypotheses(centres_uv, shape, weights=weights, gray=gray, ignore=ignore, m=m,
                           params=params, rng=rng, n_refine=1)
    if hyps:
        return hyps[0]
    pts = np.asarray(centres_uv, dtype=np.float64).reshape(-1, 2)
    kept = np.ones(len(pts), dtype=bool)
    if ignore is not None and len(pts):
        kept = ~points_on_mask(np.asarray(ignore, dtype=bool), pts, shape)
    return BandFit(False, inliers=np.zeros(len(pts), bool), kept=kept,
                   n_candidates=int(kept.sum()))


def detection_from_band(centres_uv, shape, *, weights=None, gray=None, ignore=None,
                        n_patches: int = 0, m: int = 12, params: BandParams | None = None,
                        rng=None, decide=None) -> Detection:
    """Positive patch centres (+ optional scores and grey image) → :class:`Detection`.

    The line is the band's centre line (:func:`fit_band`).  "Wire" when the band holds at
    least ``min_inliers`` patches, spans at least ``min_length_px`` and covers at least
    ``min_coverage`` of the line's visible run, and the line is not (nearly) horizontal;
    ``decide`` (optional) replaces that rule: a callable ``decide(fit, n_positives) -> bool``
    (e.g. a learned frame-level classifier on :func:`band_evidence_vector`).
    """
    p = params or BandParams()
    fit = fit_band(centres_uv, shape, weights=weights, gray=gray, ignore=ignore, m=m,
                   params=p, rng=rng)
    pts = np.asarray(centres_uv, dtype=np.float64).reshape(-1, 2)
    centres = pts[fit.kept] if len(fit.kept) else pts
    inliers = fit.inliers[fit.kept] if len(fit.kept) else fit.inliers
    common = dict(n_patches=int(n_patches), n_positives=len(centres),
                  n_inliers=fit.n_inliers, centres_uv=centres, inliers=inliers)
    tl = theta_lambda_from_line(fit.point, fit.direction, shape, p.max_abs_theta_deg) \
        if fit else None
    if decide is not None:
        found = bool(fit) and tl is not None and bool(decide(fit, len(centres)))
    else:
        found = (bool(fit) and tl is not None and fit.n_inliers >= p.min_inliers
                 and fit.length_px >= p.min_length_px and fit.coverage >= p.min_coverage)
    if not found:
        return Detection(False, theta_deg=0.0, lambda_px=NO_WIRE_LAMBDA_PX, **common)
    return Detection(True, theta_deg=float(tl[0]), lambda_px=float(tl[1]),
                     endpoints_uv=line_endpoints(fit.point, fit.direction, shape), **common)
