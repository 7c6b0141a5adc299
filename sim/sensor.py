"""From the render to the camera's image: the sky behind the scene, then the camera of
:mod:`sim.camera` in linear light.

Pixels that no geom covers show the sky of :mod:`sim.light` along each pixel's ray (at a
quarter of the resolution: it is smooth), with the sun's disc and aureole added at full
resolution; the scene's pixels are veiled by haze at their depth.  Then, in this order, as the
light goes:

1. :func:`optical_image`: water drops hanging under a wet wire, the lens's defocus by depth
   (with its own slight blur), a dirty or wet window, veiling glare and the sun's ghosts,
   vignetting: the image on the sensor, in the scene's linear units;
2. the auto-exposure meters that image and sets the exposure (:mod:`sim.camera`; the caller
   runs it: a still frame's from its drawn history, the env's frame by frame);
3. :func:`expose`: the motion blur of the exposure, the signal at the exposure's scale,
   saturation at full scale, shot and read noise drawn afresh from the generator passed in,
   the output gamma, and the JPEG compression.

The labels and the mask are not touched: they come from the geometry and the segmentation
pass.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import cv2
import numpy as np

from . import camera as cam
from .config import FrameConfig
from .light import (
    AUREOLE_RADIUS_MRAD,
    EXTINCTION_PER_VISIBILITY,
    Daylight,
    sky_radiance,
    sun_aureole,
    sun_flux,
)

__all__ = ["pixel_rays", "sky_image", "Shot", "sun_in_sky", "optical_image", "expose",
           "to_linear"]


def pixel_rays(K: np.ndarray, R_world_cam_cv: np.ndarray, width: int, height: int) -> np.ndarray:
    """Unit ray directions in the world for every pixel centre, (H, W, 3)."""
    d = _pixel_directions(K.tobytes(), width, height) @ R_world_cam_cv.T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@functools.lru_cache(maxsize=4)
def _pixel_directions(K_bytes: bytes, width: int, height: int) -> np.ndarray:
    """(x, y, 1) of every pixel centre in normalised camera coordinates, (H, W, 3)."""
    K = np.frombuffer(K_bytes, dtype=float).reshape(3, 3)
    u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    return _frozen(np.stack([x, y, np.ones_like(x)], axis=-1))


@functools.lru_cache(maxsize=4)
def _ray_length(K_bytes: bytes, width: int, height: int) -> np.ndarray:
    """|(x, y, 1)| of every pixel: the distance along its ray per unit of depth."""
    return _frozen(np.linalg.norm(_pixel_directions(K_bytes, width, height), axis=-1)
                   .astype(np.float32))


def sky_image(rays: np.ndarray, cfg: FrameConfig, to_sun: np.ndarray,
              dl: Daylight) -> np.ndarray:
    """The sky's linear radiance along ``rays`` (H, W, 3), without the sun's disc and aureole,
    in the scene's units (:mod:`sim.light`)."""
    return sky_radiance(rays, to_sun, dl, cfg.cloud_seed, cfg.visibility_m)


@dataclass
class SunSplat:
    """The sun's disc as it falls on the sensor: its flux, split over the pixels it covers."""

    rows: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    cols: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    weights: np.ndarray = field(default_factory=lambda: np.empty(0))
    flux: float = 0.0  # linear x px: the disc and the aureole inside 2 px


def sun_in_sky(sky_lin: np.ndarray, K: np.ndarray, sun_uv: tuple[float, float] | None,
               dl: Daylight) -> SunSplat:
    """Add the sun's aureole (pixel centres out to 2.5 degrees) and its disc (its flux split
    bilinearly over the pixels around its centre: the disc is two pixels across) to the sky in
    place; returns the disc's splat (whose pixels a geom may cover)."""
    if sun_uv is None or dl.direct <= 0:
        return SunSplat()
    h, w = sky_lin.shape[:2]
    f = float(K[0, 0])
    su, sv = float(sun_uv[0]), float(sun_uv[1])
    reach = AUREOLE_RADIUS_MRAD * 1e-3 * f + 1.0
    r0, r1 = int(max(np.floor(sv - reach), 0)), int(min(np.ceil(sv + reach) + 1, h))
    c0, c1 = int(max(np.floor(su - reach), 0)), int(min(np.ceil(su + reach) + 1, w))
    flux = sun_flux(dl) * f * f  # linear x px
    core = 2.0  # px: inside this the aureole goes with the disc into the splat
    if r0 < r1 and c0 < c1:
        yy, xx = np.mgrid[r0:r1, c0:c1].astype(np.float64)
        r_px = np.hypot(xx - su, yy - sv)
        theta = np.arctan(r_px / f) * 1e3
        aureole = sun_aureole(theta, dl)
        aureole[r_px < core] = 0.0
        sky_lin[r0:r1, c0:c1] += aureole[..., None].astype(np.float32) * _SUN_TINT
        flux -= float(aureole.sum())  # the aureole drawn; the rest goes to the splat
    iu, iv = int(np.floor(su)), int(np.floor(sv))
    fu, fv = su - iu, sv - iv
    rows = np.array([iv, iv, iv + 1, iv + 1])
    cols = np.array([iu, iu + 1, iu, iu + 1])
    wts = np.array([(1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv])
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    splat = SunSplat(rows[inside], cols[inside], wts[inside], max(flux, 0.0))
    if inside.any():
        add = (splat.flux * splat.weights)[:, None] * _SUN_TINT[None, :]
        np.add.at(sky_lin, (splat.rows, splat.cols), add.astype(np.float32))
    return splat


_SUN_TINT = np.ones(3, np.float32)  # the sun's colour is the light's (the sky is in white units)


@dataclass
class Shot:
    """What the camera model needs of one frame besides its render and its config."""

    K: np.ndarray
    dl: Daylight
    sun_uv: tuple[float, float] | None  # the sun's image (may lie outside), None behind
    sun_cos_axis: float  # the cosine of the sun's angle to the optical axis
    splat: SunSplat
    airlight: np.ndarray  # (3,) the haze's airlight
    cos_sun: np.ndarray | None = None  # (H/8, W/8) cos of the rays' angles to the sun
    spots: list = field(default_factory=list)  # (u, v, radius px, rgb): drops under the wire
    window_drops: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    sun_rgb: np.ndarray = field(default_factory=lambda: np.ones(3, np.float32))


def to_linear(scene_rgb: np.ndarray) -> np.ndarray:
    """The render's linear light (its values to the power 2.2), float32."""
    if scene_rgb.dtype == np.uint8:
        return cv2.LUT(np.ascontiguousarray(scene_rgb), _TO_LINEAR)
    return _TO_LINEAR[scene_rgb]


def _draw_spots(lin: np.ndarray, spots: list) -> None:
    h, w = lin.shape[:2]
    for u, v, r, rgb in spots:
        rr = r + 1.5
        r0, r1 = int(max(np.floor(v - rr), 0)), int(min(np.ceil(v + rr) + 1, h))
        c0, c1 = int(max(np.floor(u - rr), 0)), int(min(np.ceil(u + rr) + 1, w))
        if r0 >= r1 or c0 >= c1:
            continue
        yy, xx = np.mgrid[r0:r1, c0:c1].astype(np.float32)
        a = np.clip(r + 0.5 - np.hypot(xx - u, yy - v), 0, 1)[..., None]
        region = lin[r0:r1, c0:c1]
        region *= 1 - a
        region += a * np.asarray(rgb, np.float32)


def optical_image(scene_rgb: np.ndarray, background: np.ndarray, depth: np.ndarray,
                  sky_lin: np.ndarray | None, cfg: FrameConfig, shot: Shot
                  ) -> tuple[np.ndarray, dict]:
    """The image on the sensor (H, W, 3 float32, the scene's linear units) and what it had:
    the scene veiled by haze, the sky, drops under a wet wire, defocus, the window, glare,
    ghosts, vignetting.  ``depth``: metres along the axis (the render's), the sky at inf."""
    lin = to_linear(scene_rgb)
    h, w = lin.shape[:2]
    K = shot.K
    stats: dict = {}
    geo_u8 = (~background).view(np.uint8)
    # haze: Koschmieder's law at each pixel's distance (the sky has its own)
    sigma = EXTINCTION_PER_VISIBILITY / float(cfg.visibility_m)
    if geo_u8.any():
        far = cv2.minMaxLoc(depth, mask=geo_u8)[1] * 1.5  # the farthest geom's distance, >=
        if sigma * far > 2e-3:
            t = np.exp(-np.float32(sigma) * depth * _ray_length(K.tobytes(), w, h))
            t[background] = 1.0
            lin *= cam.per_pixel(t)
            lin += cam.times_rgb(cam.per_pixel(1 - t), shot.airlight.astype(np.float32))
    if shot.spots:
        _draw_spots(lin, shot.spots)
    if sky_lin is not None and background.any():
        lin = cv2.copyTo(sky_lin, background.view(np.uint8), lin)
    # the sun's disc as the lens receives it: the part of its splat no geom covers
    splat = shot.splat
    visible = 1.0
    if len(splat.weights):
        visible = float(np.sum(splat.weights * background[splat.rows, splat.cols])
                        / max(np.sum(splat.weights), 1e-12))
    sun_px = splat.flux * visible
    # defocus by depth (the sky at infinity), with the lens's own slight blur
    z = depth.copy()
    z[background] = np.inf
    f_px = float(K[0, 0])
    sigma2 = cam.defocus_sigma2(z, cfg.focus_m, f_px, cfg.f_number, cfg.blur_sigma_px)
    lin = cam.defocus(lin, sigma2, z)
    stats["coc_sky_px"] = float(cam.coc_px(np.inf, cfg.focus_m, f_px, cfg.f_number))
    # the window's drops (a wet window), then what the window's dirt and the lens scatter
    sun_on_window = shot.sun_cos_axis > 0 and shot.dl.direct > 0
    if len(shot.window_drops):
        blur = float(cam.coc_px(cam.WINDOW_DISTANCE_M, cfg.focus_m, f_px, cfg.f_number))
        lin = cam.window_drops(lin, shot.window_drops, blur)
    in_reach = (shot.sun_uv is not None and sun_on_window
                and np.hypot(shot.sun_uv[0] - (w - 1) / 2, shot.sun_uv[1] - (h - 1) / 2)
                < cam.GHOST_MARGIN * np.hypot(w / 2, h / 2))
    outside = in_reach and not len(splat.weights)
    halo = (splat.flux if outside else sun_px) if in_reach else 0.0
    dust_flux = np.pi * shot.dl.direct / shot.dl.ref if sun_on_window else 0.0
    cam.scatter(lin, cfg.window_haze, cfg.window_seed, shot.cos_sun, dust_flux,
                float(cfg.glare_fraction), shot.sun_uv if in_reach else None, halo,
                splat.flux if outside else 0.0, float(cfg.vignetting))
    if in_reach and cfg.lens_reflectance > 0:
        ghosts = cam.flare_ghosts(h, w, shot.sun_uv, halo, cfg.lens_reflectance,
                                  cfg.flare_seed)
        if ghosts is not None:
            lin += cam.times_rgb(ghosts, shot.sun_rgb)
    stats["sun_flux_px"] = float(halo)
    return lin, stats


def expose(lin: np.ndarray, cfg: FrameConfig, exposure: cam.Exposure,
           displacement: np.ndarray | None, noise: np.ndarray,
           offset: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """The camera's uint8 RGB image of the sensor's image ``lin`` with ``exposure``:
    motion blur along ``displacement`` (px over the exposure, or None; each path starting
    ``offset`` from its pixel, :func:`sim.camera.motion_blur`), the signal,
    saturation at full scale, shot and read noise (``noise``: the frame's standard normals,
    of ``lin``'s shape), the output gamma and JPEG."""
    if displacement is not None:
        lin = cam.motion_blur(lin, displacement, offset=offset)
    y = lin * np.float32(exposure.scale)
    np.clip(y, 0.0, 1.0, out=y)  # the full well
    stats: dict = {}
    sd = y * np.float32(cfg.shot_noise * exposure.gain)
    sd += np.float32((cfg.read_noise / 255.0) ** 2 + (exposure.gain * cam.PIXEL_READ_NOISE) ** 2)
    np.sqrt(sd, out=sd)
    sd *= noise
    y += sd
    # the output gamma through a table on 4096 levels
    y *= np.float32(4095)
    y += np.float32(0.5)
    np.clip(y, 0.0, 4095.0, out=y)
    image = _gamma_lut(float(cfg.gamma))[y.astype(np.uint16)]
    if cfg.jpeg_quality < 100:
        image = cam.jpeg(image, cfg.jpeg_quality)
    return image, stats


_TO_LINEAR = np.power(np.arange(256, dtype=np.float32) / 255.0, 2.2).astype(np.float32)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@functools.lru_cache(maxsize=8)
def _gamma_lut(gamma: float) -> np.ndarray:
    return _frozen((np.power(np.arange(4096) / 4095.0, gamma / 2.2) * 255 + 0.5)
                   .astype(np.uint8))

