"""The hand-eye camera as a real module: lens, auto-exposure, sensor, stray light, window and
compression.  Numbers with their sources; the table in docs/world.md repeats them.

**The module.**  An OmniVision OV7725 colour CMOS sensor (datasheet version 1.1, 2007): 640 x 480
active pixels of 6.0 µm (a 3.84 x 2.88 mm array, 1/4 inch optical format), read out at QVGA,
320 x 240, two sensor pixels to an output pixel (12 µm); AGC range 30 dB; sensitivity 3.8
V/(lux s); an M12 board lens of 2.5 mm nominal focal length, F2.0, fixed iris and fixed focus
(the OpenMV Cam's kind of board camera, with the 2.5 mm lens instead of its stock 2.8 mm).
Its vertical field of view is ``2 atan(1.44 / 2.5)`` = 59.9 degrees; the project's intrinsics
(fovy 60 degrees, f = 207.85 px, ``conventions.Intrinsics``) are a focal length of 207.85 x 12
µm = 2.494 mm, 0.2 % from the nominal 2.5 mm and well within the ±5 % focal-length tolerance
M12 lens datasheets give: the lens model here takes the intrinsics' focal length, so the two
agree exactly.

**Defocus** (:func:`coc_px`, :func:`defocus`): the thin lens's circle of confusion, diameter
``c = f A |d - s| / (d (s - f))`` on the sensor for an aperture ``A = f / N``, in output pixels
``f_px A |d - s| / (d (s - f))``; sky pixels at infinity.  It is applied as a layered blur: the
image split into layers of like blur (a Gaussian of the disc's standard deviation ``c / (2
sqrt 2)``, combined in quadrature with the lens's own blur), each blurred with its coverage and
composited back to front over the farthest, so a near object's blurred edge spreads over what is
behind it.  The lens is small (A = 1.25 mm), so the blur is small: focused at 0.2 m, 0.9 px at
0.12 m, 0.4 px at 0.3 m, 1.3 px at infinity; only the gripper, a few centimetres from the lens,
blurs by several pixels.

**Motion blur** (:func:`motion_displacement`, :func:`motion_blur`): each pixel's image moves,
over the exposure, from where the camera's pose at the exposure's start saw its scene point
(back-projected at the pixel's depth) to where the pose at its end does; the pixel integrates
its scene along that path (sampled at up to 16 points).  Exact for the rotation (depth
independent) and for the translation at each pixel's depth; what a moving object uncovers is
not seen (the render is of the end pose).

**Exposure** (:class:`AutoExposure`): exposure time, then gain (the sensor "always increases
exposure time prior to gain and reduces gain prior to exposure time", OV7675 datasheet
§4.4.8), between one row (65 µs at 30 frames/s and 510 rows a frame, the datasheet's
"electronic exposure up to 510:1") and a frame (1/30 s), and gain 1 to 31.6 (AGC range 30
dB).  The signal as a fraction of full scale is ``y = L t G q S / (78 N²)``: ISO 12232's
saturation-based speed ``S = 78 / H_sat`` and ISO 2720's ``q`` = 0.65 relating the focal-plane
exposure to the scene luminance ``L``.  ``H_sat`` is the exposure that fills the pixel's well:
10^5 electrons (the datasheet's maximum S/N of 50 dB, shot-noise limited), collected from 1.1 x
10^16 photons per m² per lux second (400-700 nm of 6500 K daylight: Planck's law weighted by
the CIE's V(λ)) over the 6 µm pixel at an effective quantum efficiency of 0.25 (assumed: the
visible band through the colour filter and the IR cut): H_sat = 1.0 lux s, S = 77 at unity
gain (ISO 80, the usual base speed of such modules; sunny daylight then takes about 1/5000 s
at F2).  The datasheet's sensitivity (3.8 V/(lux s)) would give S = 296 with a 1 V output
swing, which the datasheet does not state, and put every daylight frame at the shortest
exposure: not used.

The auto-exposure is OmniVision's average-based AEC (OV9650 implementation guide §3; OV7675 and
OV5647 datasheets): the mean luma of 4 x 4 zones with 4-bit weights (centre
weighted here) is brought into the stable region [0x68, 0x78] (AEB, AEW); outside the control
zone [0x40, 0xD0] (VPT 0xD4) the exposure doubles or halves each frame, inside it moves by
1/16 a frame, inside the stable region it holds.  A new exposure takes effect two frames later
(a rolling shutter has started the next frame's integration before this one is read out): so
the AE lags a change of the scene by several frames and overshoots, and hunts, when the
metered brightness jumps (the sun entering the view).  Its settling from the control zone's
edge (1.5 stops) takes about 17 frames, 0.6 s; the datasheet gives 10 frames (300 ms) for a
register change to settle.

**The sensor**: the signal saturates at full scale (the sun, the sky around it: blown out);
shot noise of variance ``k G y`` and read noise of ``r²`` plus the pixel's ``(G / 1000)²`` (the
datasheet's 60 dB dynamic range at unity gain, amplified by the gain), drawn afresh for every
frame.  ``k`` and ``r`` are the sensor model's draws as before (an effective full well of 1000
to 10 000 electrons per output pixel, below the raw pixel's 10^5 of the datasheet's 50 dB S/N:
the module's colour interpolation, colour matrix and edge enhancement, listed in its DSP,
amplify noise; kept so that no frame gets cleaner than before).

**Stray light** (:func:`scatter`, :func:`flare_ghosts`): a uniform veil of a fraction
``g`` of all the light entering the lens (ISO 9358's veiling glare index, 1 to 4 % drawn for a
plastic M12 lens), the sun's included when it is in or near the view, and around the sun a
halo carrying as much again with a ``θ^-3`` tail (the form of the CIE's glare spread function
for the eye, Vos and van den Berg 1999, CIE 135/1: a lens datasheet gives none); ghosts of the sun
(reflections between pairs of lens surfaces) along the line through the sun's image and the
image centre, each an out-of-focus image of the aperture carrying the sun's flux times the
product of two surface reflectances (0.5 % coated to 4 % uncoated PMMA, Fresnel's ``((n -
1)/(n + 1))²`` at n = 1.49).

**The window** (:func:`scatter`, :func:`window_drops`): a dirty window scatters a fraction
``h`` of the light (ASTM D1003's haze: under 1 % clean, tens of per cent soiled) with a smudge
pattern far out of focus; the scattered light is the image's own, spread wide, and the sun's,
with the Henyey-Greenstein phase function of mineral dust (asymmetry 0.7, Dubovik et al.
2002): the smudge lights up when the sun is near the view.  Water drops on a wet window are
small plano-convex lenses far out of focus: each shows a blurred, inverted view of its
surroundings over a soft disc.

**Compression** (:func:`jpeg`): the module streams Motion-JPEG (the USB Video Class's MJPEG
payload; ISO/IEC 10918-1 baseline JPEG), at the quality its firmware sets: drawn per frame,
encoded and decoded with OpenCV's (libjpeg's) codec.
"""

from __future__ import annotations

import functools
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.special import ndtri

__all__ = [
    "SENSOR_PIXEL_M",
    "OUTPUT_PIXEL_M",
    "LENS_FOCAL_NOMINAL_M",
    "F_NUMBER",
    "FRAME_RATE_HZ",
    "T_MIN_S",
    "T_MAX_S",
    "GAIN_MAX",
    "SATURATION_SPEED",
    "AutoExposure",
    "Exposure",
    "still_exposure",
    "ae_error_ev",
    "band_luma",
    "split_exposure",
    "Meter",
    "coc_px",
    "defocus",
    "defocus_sigma2",
    "motion_displacement",
    "rotation_from_vector",
    "relative_pose",
    "interpolate_pose",
    "motion_blur",
    "motion_bound_px",
    "flare_ghosts",
    "scatter",
    "window_drops",
    "jpeg",
    "standard_normals",
    "focal_length_m",
    "exposure_scale",
]

# --- the OV7725 (datasheet v1.1, 2007) ---
SENSOR_PIXEL_M = 6.0e-6
SENSOR_ACTIVE_PX = (640, 480)
OUTPUT_BINNING = 2  # QVGA: two sensor pixels to an output pixel
OUTPUT_PIXEL_M = SENSOR_PIXEL_M * OUTPUT_BINNING
SNR_MAX_DB = 50.0  # the datasheet's maximum S/N: shot-noise limited at full well
FULL_WELL_E = 10 ** (SNR_MAX_DB / 10)  # 1e5 electrons
QUANTUM_EFFICIENCY = 0.25  # assumed: visible band, through the colour filter and IR cut
PHOTONS_PER_LUX_S_M2 = 1.1e16  # 400-700 nm of 6500 K daylight (Planck's law, CIE V(lambda))
AGC_RANGE_DB = 30.0
GAIN_MAX = 10 ** (AGC_RANGE_DB / 20)
DYNAMIC_RANGE_DB = 60.0  # full scale over the read noise at unity gain
PIXEL_READ_NOISE = 10 ** (-DYNAMIC_RANGE_DB / 20)  # of full scale
FRAME_RATE_HZ = 30.0
ROWS_PER_FRAME = 510  # "electronic exposure up to 510:1"
T_MAX_S = 1.0 / FRAME_RATE_HZ
T_MIN_S = T_MAX_S / ROWS_PER_FRAME  # one row
# --- the lens: M12 board lens, 2.5 mm nominal, F2.0 fixed ---
LENS_FOCAL_NOMINAL_M = 2.5e-3
F_NUMBER = 2.0
# --- exposure (ISO 12232:2006 saturation-based speed; ISO 2720:1974 q) ---
ISO_Q = 0.65
# S_sat = 78 / H_sat, H_sat the focal-plane exposure (lux s) that fills the well: about 77
SATURATION_SPEED = (78.0 * QUANTUM_EFFICIENCY * PHOTONS_PER_LUX_S_M2 * SENSOR_PIXEL_M**2
                    / FULL_WELL_E)
# --- OmniVision average-based AEC (OV9650 implementation guide, defaults) ---
AEW, AEB = 0x78, 0x68  # the stable operating region of the mean luma
VPT_HIGH, VPT_LOW = 0xD0, 0x40  # the control zone (VPT 0xD4)
FAST_STEP = 2.0  # outside the control zone: exposure x2 or /2 a frame
SLOW_STEP = 1.0 / 16  # inside it: +- 1/16 a frame
AE_LATENCY_FRAMES = 2  # an exposure set now takes effect two frames later
# 4 x 4 metering zones, 4-bit weights (n/16): centre weighted
ZONE_WEIGHTS = np.array([[4, 6, 6, 4], [6, 15, 15, 6], [6, 15, 15, 6], [4, 6, 6, 4]], float)
METER_SIZE = (80, 60)  # the metered image (a quarter of the resolution: 4 x 4 zones of it)
# --- stray light ---
GLARE_CORE_PX = 1.0  # the glare spread function's core: the sun's image radius (4.65 mrad)
WINDOW_DISTANCE_M = 0.008  # assumed: the housing's window about 8 mm before the lens
GHOST_MARGIN = 1.5  # ghosts while the sun's image is within 1.5 half-diagonals of the centre
DUST_ASYMMETRY = 0.7  # Henyey-Greenstein g of mineral dust (Dubovik et al. 2002)


def focal_length_m(f_px: float) -> float:
    """The lens's focal length that gives ``f_px`` on the output pixel pitch."""
    return float(f_px) * OUTPUT_PIXEL_M


def exposure_scale(e_ref_klx: float, f_number: float = F_NUMBER) -> float:
    """Full-scale fractions per unit of linear radiance (``E_ref / pi``) per second of exposure
    at unity gain: ``y = lin * scale * t * G``."""
    luminance = e_ref_klx * 1000.0 / np.pi  # cd/m2 of a white diffuser under E_ref
    return float(luminance * ISO_Q * SATURATION_SPEED / (78.0 * f_number**2))


# ------------------------------------------------------------------ per-pixel factors
# NumPy broadcasts an (H, W) factor over an image's 3 channels (``a[..., None]``) in inner
# loops of 3 elements, at about 10 times the cost of the same products on whole rows.  These
# give the same float32 values, element for element, laid out so that the products run on
# whole rows.
def per_pixel(a: np.ndarray, channels: int = 3) -> np.ndarray:
    """``a`` (H, W) repeated over ``channels`` channels: a contiguous (H, W, C) array equal to
    ``np.broadcast_to(a[..., None], (H, W, C))``."""
    return cv2.merge([a] * channels).reshape(*a.shape, channels)


def times_rgb(img: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """``img * rgb`` for an (H, W, 3) image and a colour (3,) of its dtype, computed row by row:
    the same values."""
    h, w, c = img.shape
    flat = np.ascontiguousarray(img).reshape(h, w * c)
    return (flat * np.tile(np.asarray(rgb, img.dtype), w)).reshape(h, w, c)


# ------------------------------------------------------------------ defocus
def coc_px(depth_m, focus_m: float, f_px: float, f_number: float = F_NUMBER):
    """The thin lens's circle of confusion (diameter, output pixels) at ``depth_m`` (along the
    axis; inf for the sky) with the lens focused at ``focus_m``."""
    f = focal_length_m(f_px)
    aperture = f / f_number
    d = np.asarray(depth_m, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(np.isfinite(d), np.abs(d - focus_m) / np.maximum(d, 1e-6), 1.0)
    return f_px * aperture * rel / (focus_m - f)


def defocus_sigma2(depth_m: np.ndarray, focus_m: float, f_px: float, f_number: float,
                   lens_sigma_px: float) -> np.ndarray:
    """Per pixel, the blur's variance (px²): the circle of confusion's disc (diameter ``c``:
    variance ``c² / 8``) and the lens's own blur ``lens_sigma_px``, added.  ``depth_m``:
    float32 metres along the axis, inf for the sky."""
    f = focal_length_m(f_px)
    k = f_px * (f / f_number) / (focus_m - f)  # c = k |1 - s / d| (coc_px)
    inv = np.float32(1.0) / depth_m  # the sky: 0
    inv *= np.float32(-focus_m)
    inv += np.float32(1.0)
    inv *= inv
    inv *= np.float32(k * k / 8.0)
    inv += np.float32(lens_sigma_px**2)
    return inv


_LEVEL_RATIO = np.sqrt(2.0)  # adjacent blur layers differ by this factor in sigma
_LEVEL_MIN = 0.25  # below this sigma (px) a layer is left sharp
_SIGMA2_STEPS = 64.0  # the level table's resolution in sigma² (px²)


def _level_table() -> np.ndarray:
    s = np.sqrt(np.arange(65536) / _SIGMA2_STEPS)
    lv = np.rint(np.log(np.maximum(s, 1e-6) / _LEVEL_MIN) / np.log(_LEVEL_RATIO))
    out = (np.clip(lv, -1, 30) + 1).astype(np.uint8)  # 0: sharp
    out.flags.writeable = False
    return out


_LEVELS = _level_table()


def _level_sigma(k: int) -> float:
    return 0.0 if k == 0 else _LEVEL_MIN * _LEVEL_RATIO ** (k - 1)


def _blur(img: np.ndarray, sigma: float) -> np.ndarray:
    if sigma < _LEVEL_MIN:
        return img
    return cv2.GaussianBlur(img, (0, 0), float(sigma), borderType=cv2.BORDER_REFLECT)


def _row_runs(rows: np.ndarray) -> list[tuple[int, int]]:
    """Runs of consecutive row indices (sorted): [(first, last + 1), ...]."""
    if not len(rows):
        return []
    breaks = np.flatnonzero(np.diff(rows) > 1)
    starts = np.concatenate([[rows[0]], rows[breaks + 1]])
    ends = np.concatenate([rows[breaks], [rows[-1]]]) + 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def defocus(lin: np.ndarray, sigma2_px: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
    """``lin`` blurred by the per-pixel Gaussian of variance ``sigma2_px``: layers of like
    sigma (a factor of sqrt 2 apart).  The most common is blurred whole; a layer nearer than
    it and more blurred is blurred with its coverage and composited over it (back to front,
    so that its blurred edge spreads over what lies behind it); any other layer takes its own
    blur at its own pixels."""
    h, w = sigma2_px.shape
    idx = np.minimum(sigma2_px * np.float32(_SIGMA2_STEPS), np.float32(65535)).astype(np.uint16)
    level = _LEVELS[idx]
    counts = cv2.calcHist([level], [0], None, [32], [0, 32]).ravel()
    present = np.flatnonzero(counts)
    base = int(present[np.argmax(counts[present])])
    out = _blur(lin, _level_sigma(base))
    if out is lin:
        out = lin.copy()
    if len(present) == 1:
        return out
    far = np.minimum(depth_m, np.float32(1e4))
    depth_of = {int(k): cv2.mean(far, mask=(level == k).view(np.uint8))[0] for k in present}
    for k in sorted((int(k) for k in present if k != base), key=lambda k: -depth_of[k]):
        mask = level == k
        sig = _level_sigma(k)
        over = sig > _level_sigma(base) and depth_of[k] < depth_of[base]
        pad = int(np.ceil(3 * sig)) + 1
        for r0, r1 in _row_runs(np.flatnonzero(mask.any(axis=1))):
            cols = np.flatnonzero(mask[r0:r1].any(axis=0))
            r0, r1 = max(r0 - pad, 0), min(r1 + pad, h)
            c0, c1 = max(int(cols[0]) - pad, 0), min(int(cols[-1]) + pad + 1, w)
            m = mask[r0:r1, c0:c1]
            region = out[r0:r1, c0:c1]
            if not over:  # gather: this layer's blur at its own pixels
                blurred = _blur(lin[r0:r1, c0:c1], sig)
                cv2.copyTo(blurred, m.view(np.uint8), region)
                continue
            a = m.astype(np.float32)
            colour = lin[r0:r1, c0:c1] * per_pixel(a)
            a_b = _blur(a, sig)
            c_b = _blur(colour, sig)
            region *= per_pixel(1.0 - a_b)
            region += c_b
    return out


# ------------------------------------------------------------------ motion blur
def rotation_from_vector(rv: np.ndarray) -> np.ndarray:
    """The rotation matrix of the rotation vector ``rv`` (axis times angle, Rodrigues)."""
    rv = np.asarray(rv, dtype=float)
    a = float(np.linalg.norm(rv))
    if a < 1e-12:
        return np.eye(3)
    k = rv / a
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector of the rotation matrix ``R`` (its inverse)."""
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    a = float(np.arccos(c))
    if a < 1e-9:
        return np.zeros(3)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return v * (a / (2 * np.sin(a))) if a < np.pi - 1e-6 else v * 0 + _axis_pi(R) * a


def _axis_pi(R: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh((R + R.T) / 2)
    return v[:, int(np.argmax(w))]


def relative_pose(T_a: np.ndarray, T_b: np.ndarray) -> np.ndarray:
    """``T_b`` in the frame of ``T_a`` (both world from camera)."""
    R = T_a[:3, :3].T @ T_b[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R
    out[:3, 3] = T_a[:3, :3].T @ (T_b[:3, 3] - T_a[:3, 3])
    return out


def interpolate_pose(T_a: np.ndarray, T_b: np.ndarray, s: float) -> np.ndarray:
    """The pose a fraction ``s`` of the way from ``T_a`` to ``T_b`` (constant twist)."""
    rel = relative_pose(T_a, T_b)
    step = np.eye(4)
    step[:3, :3] = rotation_from_vector(s * rotation_vector(rel[:3, :3]))
    step[:3, 3] = s * rel[:3, 3]
    return T_a @ step


@functools.lru_cache(maxsize=4)
def _normalised_grid(K_bytes: bytes, width: int, height: int):
    K = np.frombuffer(K_bytes, dtype=float).reshape(3, 3)
    u, v = np.meshgrid(np.arange(width, dtype=np.float32), np.arange(height, dtype=np.float32))
    x = ((u - K[0, 2]) / K[0, 0]).astype(np.float32)
    y = ((v - K[1, 2]) / K[1, 1]).astype(np.float32)
    for a in (u, v, x, y):
        a.flags.writeable = False
    return u, v, x, y


def motion_displacement(K: np.ndarray, depth_m: np.ndarray, T_start_end: np.ndarray,
                        max_depth_m: float = 1.0e4) -> np.ndarray:
    """Per pixel, where the camera at the exposure's start saw the scene point that the
    camera at its end sees at the pixel, minus the pixel: (H, W, 2) float32 pixels.
    ``T_start_end``: the end camera's pose in the start camera's frame (CV convention)."""
    h, w = depth_m.shape
    _, _, x, y = _normalised_grid(np.ascontiguousarray(K, dtype=float).tobytes(), w, h)
    z = np.minimum(depth_m, np.float32(max_depth_m)).astype(np.float32)
    R = T_start_end[:3, :3].astype(np.float32)
    t = T_start_end[:3, 3].astype(np.float32)
    # X_start = R (z x, z y, z) + t; divide by z: R (x, y, 1) + t / z
    inv_z = 1.0 / z
    X = R[0, 0] * x + R[0, 1] * y + R[0, 2] + t[0] * inv_z
    Y = R[1, 0] * x + R[1, 1] * y + R[1, 2] + t[1] * inv_z
    Z = R[2, 0] * x + R[2, 1] * y + R[2, 2] + t[2] * inv_z
    Z = np.maximum(Z, np.float32(1e-3))
    du = K[0, 0] * (X / Z - x)
    dv = K[1, 1] * (Y / Z - y)
    return np.stack([du, dv], axis=-1).astype(np.float32)


def motion_bound_px(T_start_end: np.ndarray, f_px: float, near_m: float,
                    corner: float = 1.93) -> float:
    """An upper bound of any pixel's motion over the exposure (px): the rotation's angle and
    the translation over the nearest depth ``near_m``, times ``f_px`` and ``corner`` (1 +
    (r/f)^2 at the image's corner, 1.93 for the project's camera)."""
    angle = float(np.linalg.norm(rotation_vector(T_start_end[:3, :3])))
    trans = float(np.linalg.norm(T_start_end[:3, 3]))
    return f_px * corner * (angle + trans / max(near_m, 1e-3))


def motion_blur(lin: np.ndarray, disp: np.ndarray, max_samples: int = 16,
                offset: np.ndarray | None = None) -> np.ndarray:
    """``lin`` integrated along each pixel's path ``p + offset(p) + s disp(p)``, s in [0, 1]
    (sampled at one point per 0.75 px of the longest path, 2 to ``max_samples``; no offset:
    the paths start at their pixels)."""
    longest = float(np.sqrt(np.max(disp[..., 0] ** 2 + disp[..., 1] ** 2)))
    n = int(min(max_samples, max(2, np.ceil(longest / 0.75) + 1)))
    h, w = lin.shape[:2]
    u = np.arange(w, dtype=np.float32)[None, :]
    v = np.arange(h, dtype=np.float32)[:, None]
    if offset is not None:
        u, v = u + offset[..., 0], v + offset[..., 1]
    acc = np.zeros_like(lin)
    for k in range(n):
        s = np.float32((k + 0.5) / n)
        mx = u + s * disp[..., 0]
        my = v + s * disp[..., 1]
        acc += cv2.remap(lin, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    acc *= np.float32(1.0 / n)
    return acc


# ------------------------------------------------------------------ exposure
@dataclass(frozen=True)
class Exposure:
    """One frame's exposure: time (s), gain, and ``scale`` (full-scale fractions per unit of
    linear radiance: ``y = lin * scale``)."""

    time_s: float
    gain: float
    scale: float


def split_exposure(scale: float, unit_scale: float) -> Exposure:
    """The exposure time and gain that give ``scale``, time first (within one row and a
    frame), then gain (1 to the AGC's ceiling); ``unit_scale``: the scale per second at unity
    gain (:func:`exposure_scale`)."""
    t = float(np.clip(scale / unit_scale, T_MIN_S, T_MAX_S))
    g = float(np.clip(scale / (unit_scale * t), 1.0, GAIN_MAX))
    return Exposure(t, g, unit_scale * t * g)


class Meter:
    """The AEC's mean luma (0-255, 4 x 4 weighted zones) of one frame's linear radiance at any
    exposure scale."""

    def __init__(self, lin: np.ndarray, vignette: np.ndarray | None, out_gamma: float) -> None:
        lum = cv2.resize(lin, METER_SIZE, interpolation=cv2.INTER_AREA)
        lum = lum @ np.array([0.2126, 0.7152, 0.0722], np.float32)
        if vignette is not None:
            lum *= cv2.resize(vignette, METER_SIZE, interpolation=cv2.INTER_AREA)
        w, h = METER_SIZE
        zone = np.kron(ZONE_WEIGHTS, np.ones((h // 4, w // 4)))
        self._weights = (zone / zone.sum()).astype(np.float32).ravel()
        self._lum = lum.astype(np.float32).ravel()
        self._exp = float(out_gamma) / 2.2

    def saturated(self, scale: float) -> float:
        """The share of the (half-resolution) image at full scale with ``scale``."""
        return float(np.count_nonzero(self._lum >= np.float32(1.0 / scale))) / self._lum.size

    def yavg(self, scale: float) -> float:
        y = np.minimum(self._lum * np.float32(scale), np.float32(1.0))
        np.power(y, np.float32(self._exp), out=y)
        return 255.0 * float(y @ self._weights)

    def scale_for(self, yavg: float, guess: float | None = None, tol_ev: float = 0.01) -> float:
        """The exposure scale at which the mean luma is ``yavg``, to ``tol_ev`` stops: secant
        steps in log scale from ``guess`` (default: the unclipped mean's answer), bisection
        once the answer is bracketed."""
        if guess is None:
            mean = float(self._lum @ self._weights)
            guess = (yavg / 255.0) ** (1.0 / self._exp) / max(mean, 1e-12)
        target = np.log(yavg)
        x0 = np.log2(guess)
        f0 = np.log(max(self.yavg(2.0**x0), 1e-9)) - target
        if abs(f0) < 1e-4:
            return float(2.0**x0)
        # luma ~ scale^exp where nothing saturates: the first step
        x1 = x0 - f0 / (self._exp * np.log(2.0))
        lo, hi = (-80.0, 80.0)
        for _ in range(30):
            f1 = np.log(max(self.yavg(2.0**x1), 1e-9)) - target
            if f1 < 0:
                lo = max(lo, x1)
            else:
                hi = min(hi, x1)
            if abs(x1 - x0) < tol_ev or hi - lo < tol_ev:
                return float(2.0**x1)
            if f1 == f0:
                x_new = 0.5 * (lo + hi) if hi - lo < 100 else x1 + (2.0 if f1 < 0 else -2.0)
            else:
                x_new = x1 - f1 * (x1 - x0) / (f1 - f0)
            if not lo < x_new < hi:  # outside the bracket: bisect (or widen)
                x_new = 0.5 * (lo + hi) if hi - lo < 100 else x1 + (4.0 if f1 < 0 else -4.0)
            x0, f0, x1 = x1, f1, x_new
        return float(2.0**x1)


def band_luma(position: float) -> float:
    """The mean luma at ``position`` (-1 to 1) across the AEC's stable region."""
    return 0.5 * (AEB + AEW) + 0.5 * (AEW - AEB) * float(np.clip(position, -1, 1))


class AutoExposure:
    """OmniVision's average-based AEC with its two-frame latency (module docstring).

    Its state is in the sensor's registers: ``register``, the exposure (time x gain, s) last
    decided; ``pending``, those decided for the next frames, the first in effect now.  So a
    change of the light (``unit_scale``, set before each frame) changes the image until the
    AEC has followed it.  :meth:`frame` exposes one sensor frame of ``meter`` and returns
    the exposure it was taken with.
    """

    def __init__(self, scale: float, unit_scale: float) -> None:
        self.unit_scale = float(unit_scale)
        e = split_exposure(scale, self.unit_scale)
        self.register = e.time_s * e.gain
        self.pending: deque[float] = deque([self.register] * AE_LATENCY_FRAMES)
        self.last_yavg = float("nan")

    def exposure(self) -> Exposure:
        """The exposure in effect for the next frame."""
        return split_exposure(self.pending[0] * self.unit_scale, self.unit_scale)

    def frame(self, meter: Meter) -> Exposure:
        e = split_exposure(self.pending.popleft() * self.unit_scale, self.unit_scale)
        y = meter.yavg(e.scale)
        self.last_yavg = y
        if y > VPT_HIGH:
            step = 1.0 / FAST_STEP
        elif y < VPT_LOW:
            step = FAST_STEP
        elif y > AEW:
            step = 1.0 - SLOW_STEP
        elif y < AEB:
            step = 1.0 + SLOW_STEP
        else:
            step = 1.0
        self.register = float(np.clip(self.register * step, T_MIN_S, T_MAX_S * GAIN_MAX))
        self.pending.append(self.register)
        return e


def still_exposure(meter: Meter, unit_scale: float, band: float, step_ev: float,
                   frames: int) -> Exposure:
    """A still frame's exposure: the AEC had settled at ``band`` (-1 to 1) across its stable
    region on the view before the camera moved, a view ``step_ev`` stops darker than this one
    (negative: brighter), and has run ``frames`` sensor frames on this view since."""
    before = meter.scale_for(band_luma(band)) * 2.0**step_ev
    ae = AutoExposure(before, unit_scale)
    for _ in range(int(frames)):
        ae.frame(meter)
    return ae.frame(meter)


def ae_error_ev(meter: Meter, exposure: Exposure) -> float:
    """The exposure's error in stops: against the scale that puts the mean luma at the middle
    of the AEC's stable region (beyond the exposure's limits, the limit's error too)."""
    return float(np.log2(exposure.scale / meter.scale_for(band_luma(0.0), exposure.scale)))


# ------------------------------------------------------------------ stray light
def _psf(r: np.ndarray) -> np.ndarray:
    """The glare spread function's halo (per px², integrating to 1 over the plane)."""
    r0 = GLARE_CORE_PX
    return r0 / (2.0 * np.pi * (r0 * r0 + r * r) ** 1.5)


@functools.lru_cache(maxsize=4)
def _grid(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    yy.flags.writeable = False
    xx.flags.writeable = False
    return yy, xx


@functools.lru_cache(maxsize=16)
def lens_ghosts(seed: int) -> tuple[tuple[float, float, tuple[float, float, float]], ...]:
    """A lens's ghosts (position along the sun-centre line, radius px, tint) of ``seed``: the
    reflections between pairs of its surfaces (a four-element lens: a few bright ones)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(int(rng.integers(3, 6))):
        m = float(rng.uniform(-1.3, 1.1))
        r = float(np.exp(rng.uniform(np.log(4.0), np.log(40.0))))
        # anti-reflection coatings leave a coloured residual (green, amber or violet)
        tint = [(0.7, 1.0, 0.6), (1.0, 0.8, 0.5), (0.8, 0.6, 1.0)][int(rng.integers(3))]
        out.append((m, r, tint))
    return tuple(out)


def flare_ghosts(h: int, w: int, sun_uv, sun_flux_px: float, reflectance: float,
                 seed: int) -> np.ndarray | None:
    """The ghosts of the sun (linear, H x W x 3) or None when the sun is too far out."""
    if sun_uv is None or sun_flux_px <= 0:
        return None
    cu, cv = (w - 1) / 2.0, (h - 1) / 2.0
    su, sv = float(sun_uv[0]) - cu, float(sun_uv[1]) - cv
    if np.hypot(su, sv) > GHOST_MARGIN * np.hypot(w / 2, h / 2):
        return None
    out = None
    yy, xx = _grid(h, w)
    for m, r, tint in lens_ghosts(seed):
        gu, gv = cu + m * su, cv + m * sv
        edge = max(1.0, 0.15 * r)
        r0, r1 = int(max(gv - r - edge, 0)), int(min(gv + r + edge + 1, h))
        c0, c1 = int(max(gu - r - edge, 0)), int(min(gu + r + edge + 1, w))
        if r0 >= r1 or c0 >= c1:
            continue
        level = sun_flux_px * reflectance**2 / (np.pi * r * r)
        d = np.hypot(xx[r0:r1, c0:c1] - np.float32(gu), yy[r0:r1, c0:c1] - np.float32(gv))
        disc = np.clip((np.float32(r) - d) / np.float32(edge) + 0.5, 0, 1)
        if out is None:
            out = np.zeros((h, w, 3), np.float32)
        out[r0:r1, c0:c1] += (disc * np.float32(level))[..., None] * np.asarray(tint, np.float32)
    return out


@functools.lru_cache(maxsize=8)
def smudge_map(seed: int, h: int, w: int) -> np.ndarray:
    """A dirty window's smudge pattern (0 to about 2, mean 1), far out of focus: smooth, so
    drawn at an eighth of the resolution and enlarged."""
    rng = np.random.default_rng(seed)
    small = rng.random((6, 8)).astype(np.float32)
    fine = rng.random((12, 16)).astype(np.float32)
    size = (max(w // 8, 1), max(h // 8, 1))
    m = (cv2.resize(small, size, interpolation=cv2.INTER_CUBIC)
         + 0.5 * cv2.resize(fine, size, interpolation=cv2.INTER_CUBIC))
    m = np.clip(m, 0, None)
    m = cv2.resize(m, (w, h), interpolation=cv2.INTER_LINEAR)
    m /= m.mean()
    m.flags.writeable = False
    return m


@functools.lru_cache(maxsize=4)
def _radius2(h: int, w: int) -> np.ndarray:
    """The squared distance from the image centre, 1 at the corners, (H, W) float32."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    r2 = r2.astype(np.float32)
    r2.flags.writeable = False
    return r2


def henyey_greenstein(cos_theta, g: float = DUST_ASYMMETRY):
    """The Henyey-Greenstein phase function (sr^-1, integrating to 1)."""
    return (1 - g * g) / (4 * np.pi * (1 + g * g - 2 * g * cos_theta) ** 1.5)


@functools.lru_cache(maxsize=4)
def _scatter_maps(seed: int, h: int, w: int, haze: float, glare: float, vignetting: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the image's factor (H, W, 3): what the dirt and the veil leave of each pixel's light,
    times the relative illumination; the dirt's share at an eighth of the resolution and the
    relative illumination there, (h/8, w/8, 1) each)."""
    s = smudge_map(seed, h, w) * np.float32(haze)
    vig = _radius2(h, w) * np.float32(-vignetting)
    vig += np.float32(1.0)
    keep = np.float32(1.0) - s
    keep *= vig
    keep *= np.float32(1 - glare)
    keep = per_pixel(keep)  # (H, W, 3): the image's channels in whole rows
    small = (w // 8, h // 8)
    s_small = cv2.resize(s, small, interpolation=cv2.INTER_AREA)[..., None]
    vig_small = cv2.resize(vig, small, interpolation=cv2.INTER_AREA)[..., None]
    for a in (keep, s_small, vig_small):
        a.flags.writeable = False
    return keep, s_small, vig_small


def scatter(lin: np.ndarray, haze: float, seed: int, cos_sun_small: np.ndarray | None,
            dust_flux: float, glare: float, sun_uv, halo_flux_px: float,
            outside_flux_px: float, vignetting: float) -> None:
    """In place: the dirty window, the lens's veiling glare and the relative illumination, in
    one pass.  The window's dirt (:func:`smudge_map` x ``haze``) replaces its share of each
    pixel's light with the image's own light spread wide and the sun's scattered towards the
    pixel by the dust (``dust_flux``: pi E_dn / E_ref; ``cos_sun_small``: each ray's cosine to
    the sun at an eighth of the resolution); the lens's veiling glare (ISO 9358's index)
    takes ``glare`` of all the light entering the lens (a sun just outside the view's
    ``outside_flux_px`` too) and spreads it evenly, and adds the sun's halo (``halo_flux_px``
    at ``sun_uv``, ``glare`` of it, falling as ``r^-3``); all of it is then
    vignetted (the glare's veil aside).  The scattered light is smooth: it is computed at an
    eighth of the resolution and added once."""
    h, w = lin.shape[:2]
    keep, s_small, vig_small = _scatter_maps(int(seed), h, w, float(haze), float(glare),
                                             float(vignetting))
    small = cv2.resize(lin, (w // 8, h // 8), interpolation=cv2.INTER_AREA)
    total = small.reshape(-1, small.shape[2]).sum(axis=0, dtype=np.float64) * 64.0
    add = cv2.GaussianBlur(small, (0, 0), 4.0) if haze > 0 else np.zeros_like(small)
    if haze > 0 and cos_sun_small is not None and dust_flux > 0:
        add += (henyey_greenstein(cos_sun_small) * np.float32(dust_flux))[..., None]
    add *= s_small
    add *= vig_small * np.float32(1 - glare)
    add += ((total + outside_flux_px) * (glare / (h * w))).astype(np.float32)  # the veil
    lin *= keep
    lin += cv2.resize(add, (w, h), interpolation=cv2.INTER_LINEAR)
    if sun_uv is None or halo_flux_px <= 0 or glare <= 0:
        return
    _add_halo(lin, glare, sun_uv, halo_flux_px)


def _add_halo(lin: np.ndarray, fraction: float, sun_uv, flux_px: float,
              floor: float = 1e-4) -> None:
    """The sun's glare halo, carrying ``fraction`` of its flux, falling as ``r^-3``, drawn out
    to where it is under ``floor``."""
    h, w = lin.shape[:2]
    reach = (fraction * flux_px * GLARE_CORE_PX / (2 * np.pi * floor)) ** (1 / 3)
    su, sv = float(sun_uv[0]), float(sun_uv[1])
    r0, r1 = int(max(sv - reach, 0)), int(min(sv + reach + 1, h))
    c0, c1 = int(max(su - reach, 0)), int(min(su + reach + 1, w))
    if r0 >= r1 or c0 >= c1:
        return
    yy, xx = _grid(h, w)
    r = np.hypot(xx[r0:r1, c0:c1] - np.float32(su), yy[r0:r1, c0:c1] - np.float32(sv))
    lin[r0:r1, c0:c1] += (_psf(r) * np.float32(flux_px * fraction))[..., None]


def window_drops(lin: np.ndarray, drops: np.ndarray, blur_px: float) -> np.ndarray:
    """Water drops on the window: each (u, v, radius px) a soft disc showing a blurred view of
    its surroundings, inverted about its centre (a plano-convex lens far out of focus); its
    edge spread over ``blur_px``, the window's circle of confusion."""
    if len(drops) == 0:
        return lin
    h, w = lin.shape[:2]
    small = cv2.resize(lin, (w // 4, h // 4), interpolation=cv2.INTER_AREA)
    blurred = cv2.resize(cv2.GaussianBlur(small, (0, 0), 2.0), (w, h),
                         interpolation=cv2.INTER_LINEAR)
    out = lin
    yy, xx = _grid(h, w)
    for u, v, r in drops:
        reach = r + 0.5 * blur_px + 2
        r0, r1 = int(max(v - reach, 0)), int(min(v + reach + 1, h))
        c0, c1 = int(max(u - reach, 0)), int(min(u + reach + 1, w))
        if r0 >= r1 or c0 >= c1:
            continue
        dx, dy = xx[r0:r1, c0:c1] - np.float32(u), yy[r0:r1, c0:c1] - np.float32(v)
        d = np.hypot(dx, dy)
        # the disc seen through the window's defocus: a ramp as wide as its blur circle, and
        # a drop smaller than the blur circle spread thinner
        cover = min(1.0, (2.0 * r / max(blur_px, 1.0)) ** 2)
        a = np.clip((np.float32(r) - d) / np.float32(max(blur_px, 1.0)) + 0.5, 0, 1) * cover
        # the drop's view: inverted, taking in about twice its own width
        mx = np.clip(np.float32(u) - 2.0 * dx, 0, w - 1).astype(np.float32)
        my = np.clip(np.float32(v) - 2.0 * dy, 0, h - 1).astype(np.float32)
        view = cv2.remap(blurred, mx, my, cv2.INTER_LINEAR)
        region = out[r0:r1, c0:c1]
        region *= (1 - a)[..., None]
        region += view * (0.93 * a)[..., None]  # two water-air surfaces pass about 93 %
    return out


# ------------------------------------------------------------------ noise
# Standard normal variates by inverse transform sampling of 16-bit uniforms: the normal's
# quantiles at the 65536 midpoints (tails cut at 4.3 sigma), eight times as fast as drawing
# float normals, every frame afresh.
_NORMAL_QUANTILES = ndtri((np.arange(65536) + 0.5) / 65536).astype(np.float32)
_NORMAL_QUANTILES.flags.writeable = False


def standard_normals(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Standard normal variates of ``shape`` (float32) from ``rng``."""
    n = int(np.prod(shape))
    u = np.frombuffer(rng.bytes(2 * n), dtype=np.uint16).reshape(shape)
    return np.take(_NORMAL_QUANTILES, u)


# ------------------------------------------------------------------ compression
def jpeg(image: np.ndarray, quality: int) -> np.ndarray:
    """``image`` (RGB uint8) through OpenCV's JPEG encoder at ``quality`` and back."""
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(image[..., ::-1]),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
