"""Stage 5 of the band step: the band's centre line refined from the wire's two silhouette
edges in the image (:func:`refine_with_edges`)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from .geometry import canon, normal
from .params import BandParams

__all__ = ["refine_with_edges"]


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
    n = normal(direction)
    oo = np.arange(lo_o, hi_o + 1, dtype=np.float64)
    prof, full = _chunk_profiles(img, point, direction, n, t0, n_along, cl, oo, p, ignore)
    e, tables = _step_tables(prof, full, st)
    edge_pos = oo[e] - 0.5
    # slope search: the range grows as the band gets shorter (its angle is less certain), the
    # step keeps the ends of the strip within a quarter pixel; coarse, then fine
    span = max(float(n_along), 8.0)
    search = (max(p.edge_max_slope, p.edge_slope_reach_px / span), 0.5 / span)
    found = []
    for base_off, base_slope, sgn in ((lo_m, l1, -1.0), (hi_m, h1, 1.0)):
        edge = _strongest_edge(tables, edge_pos, tc - tm, base_off, base_slope, sgn, p, search)
        if edge is None:
            return {"ok": False, "chunks": 0}
        found.append(edge)
    return _centre_between(found, point, direction, n, (l1, h1), (lo_m, hi_m, tm), nch, p)


def _chunk_profiles(img, point, direction, n, t0, n_along, cl, oo, p: BandParams, ignore):
    """(profiles (chunks, offsets, channels), full (chunks, offsets)): the image resampled
    into a strip straightened along the line (rows ``t0 + k`` along, columns ``oo`` across, 1
    px apart; ``cv2.remap``, colour channels kept, a high-pass texture channel added with
    ``edge_texture_weight``), averaged over chunks of ``cl`` rows, its pixels outside the image
    or on ``ignore`` left out; ``full``: every row of the chunk valid at that offset."""
    h, w, nc = img.shape
    n_off = len(oo)
    tt = t0 + np.arange(n_along, dtype=np.float64)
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
    nch = n_along // cl
    cnt = valid.reshape(nch, cl, n_off).sum(axis=1)
    prof = (strip * valid[..., None]).reshape(nch, cl, n_off, nc).sum(axis=1)
    prof /= np.maximum(cnt, 1)[..., None]
    return prof, cnt >= cl


def _step_tables(prof: np.ndarray, full: np.ndarray, st: int):
    """(edge indices e, the slope searches' tables): each chunk's step profile, the mean of
    the ``st`` offsets after each edge index minus the mean of the ``st`` before (a box step
    filter), valid where every offset of both boxes is."""
    nch, n_off, nc = prof.shape
    Q = np.zeros((nch, n_off + 1, nc))
    np.cumsum(prof, axis=1, out=Q[:, 1:])
    F = np.zeros((nch, n_off + 1), dtype=np.int64)
    np.cumsum(~full, axis=1, out=F[:, 1:])
    # step at edge index e (between offsets e-1 and e): mean[e, e+st) - mean[e-st, e)
    e = np.arange(st, n_off - st + 1)
    step = (Q[:, e + st] - 2 * Q[:, e] + Q[:, e - st]) / st  # (nch, ne, nc)
    okst = (F[:, e + st] - F[:, e - st]) == 0  # (nch, ne)
    step *= okst[..., None]
    return e, _shear_tables(step, okst)  # shared by the four slope searches


def _strongest_edge(tables, edge_pos, tc, base_off: float, base_slope: float, sgn: float,
                    p: BandParams, search: tuple[float, float]):
    """[offset at the strip's middle, slope, mean step per chunk, chunks] of the strongest
    line of steps near one band edge (``base_off`` and ``base_slope`` at the strip's middle;
    ``sgn`` -1 for the low edge, +1 for the high one): within ``[-edge_inside_px,
    edge_outside_px]`` of it across, outside positive; its slope searched within
    ``search[0]`` of the edge's at steps of 4 ``search[1]``, then within 4 ``search[1]`` of
    the best at steps of ``search[1]``.  None when no edge index lies in that window."""
    rel = sgn * (edge_pos - base_off)  # > 0: outside the band
    win = (rel <= p.edge_outside_px) & (rel >= -p.edge_inside_px)
    if not win.any():
        return None
    wi = np.flatnonzero(win)
    cols = np.arange(max(0, wi[0] - 1), min(len(edge_pos), wi[-1] + 2))  # window +- 1
    wcol = win[cols]
    best = None
    reach, fine = search
    centre, half, stp = base_slope, reach, 4 * fine
    for _ in range(2):
        slopes = centre + np.arange(-half, half + 1e-12, stp)
        S, support = _sheared_sum(tables, tc, slopes, cols)  # (ns, ncols)
        Sw = np.where(wcol[None, :], S, -1.0)
        k = int(np.argmax(Sw))
        s_i, j = divmod(k, len(cols))
        best = (S, support, slopes, s_i, j)
        centre, half, stp = slopes[s_i], 4 * fine, fine
    S, support, slopes, s_i, j = best
    frac = float(_subpixel(np.maximum(S[s_i], 0)[None, :], np.array([j]))[0])
    cnt_i = int(support[s_i, j])
    return [edge_pos[cols[j]] + frac, slopes[s_i], float(S[s_i, j]) / max(1, cnt_i), cnt_i]


def _centre_between(found, point, direction, n, slopes, middle, nch: int, p: BandParams):
    """The refinement's result (:func:`refine_with_edges`) from the two edges ``found``;
    ``slopes`` (l1, h1) the band edges', ``middle`` (lo_m, hi_m, tm) their offsets at the
    strip's middle and where that is along the line."""
    (l1, h1), (lo_m, hi_m, tm) = slopes, middle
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
    new_dir = canon(direction + b_mid * n)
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
    column of the two pairwise tables is padding, never used).  The steps and differences are
    kept channel first (channels, chunk x edge index), so that the per-pixel factors of the
    gathered values broadcast over whole rows."""
    nch, ne, nc = step.shape
    diff = np.zeros_like(step)
    np.subtract(step[:, 1:], step[:, :-1], out=diff[:, :-1])
    okpair = np.zeros((nch, ne), dtype=bool)
    np.logical_and(ok[:, :-1], ok[:, 1:], out=okpair[:, :-1])
    return (np.ascontiguousarray(step.reshape(nch * ne, nc).T),
            np.ascontiguousarray(diff.reshape(nch * ne, nc).T), okpair.reshape(-1), nch, ne)

def _sheared_sum(tables, tc: np.ndarray, slopes: np.ndarray, cols: np.ndarray):
    """For each slope s and edge index o in ``cols``: Σ_c |Σ_k step[k](o + s·tc[k])| (linear
    interpolation along the offsets) and the number of chunks with a valid step there
    (``tables``: :func:`_shear_tables` of the step profiles and their validity)."""
    step, diff, okpair, nch, ne = tables
    shift = slopes[:, None] * tc[None, :]  # (ns, nch)
    pos = cols[None, None, :] + shift[:, :, None]  # (ns, nch, ncols)
    i0 = np.floor(pos).astype(np.int64)
    fr = pos - i0
    inside = (i0 >= 0) & (i0 + 1 < ne)
    np.minimum(np.maximum(i0, 0, out=i0), ne - 2, out=i0)
    i0 += (np.arange(nch) * ne)[None, :, None]  # flat (chunk, edge) index
    vals = step.take(i0, axis=1)
    vals += fr * diff.take(i0, axis=1)  # (nc, ns, nch, ncols)
    good = inside & okpair.take(i0)
    vals *= good
    # over the chunks, then the channels, in order (as the sums over the axes of a channel-last
    # layout add them: the same values)
    return np.abs(vals.sum(axis=2)).sum(axis=0), good.sum(axis=1)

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
