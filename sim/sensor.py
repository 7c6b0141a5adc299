"""What the camera adds: the sky behind the scene, glare, and the sensor model.

Pixels that no geom covers are filled with a procedural sky (gradient, sun disc and halo, clouds)
evaluated along each pixel's ray, so backlight and a sun in the frame are real.  The sensor model
then works in linear light: exposure error, vignetting, veiling glare when the sun is near the
view, shot noise (variance proportional to the signal) and read noise, a slight optical blur,
and the output gamma.  Every random draw comes from the generator passed in.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from .config import FrameConfig

__all__ = ["pixel_rays", "sky_image", "apply_sensor", "sky_linear", "glare_image", "finish_sensor"]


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


@functools.lru_cache(maxsize=8)
def _cloud_waves(seed: int) -> tuple[tuple[float, np.ndarray, float, float], ...]:
    """The cloud field's waves of ``seed``: (frequency, direction, phase, weight) each."""
    rng = np.random.default_rng(seed)
    waves = []
    for octave in range(4):
        freq = 3.0 * 2.0**octave
        for _ in range(3):
            w = rng.normal(size=3)
            w /= np.linalg.norm(w)
            waves.append((freq, _frozen(w), rng.uniform(0, 2 * np.pi), 2.0**octave))
    return tuple(waves)


def _cloud_field(rays: np.ndarray, seed: int) -> np.ndarray:
    acc = np.zeros(rays.shape[:2])
    scaled = {}  # freq * rays, once per octave
    for freq, w, phase, weight in _cloud_waves(seed):
        if freq not in scaled:
            scaled[freq] = freq * rays
        wave = scaled[freq] @ w
        wave += phase
        np.sin(wave, out=wave)
        wave /= weight
        acc += wave
    return acc / 3.0


def sky_image(rays: np.ndarray, cfg: FrameConfig, to_sun: np.ndarray, sun_rgb: np.ndarray):
    """Sky radiance in display units [0, ~1.5] along ``rays`` (H, W, 3)."""
    elev = np.clip(rays[..., 2], -1, 1)
    cloud = cfg.cloud_cover
    zenith = np.array([0.25, 0.45, 0.85]) * (1 - cloud) + np.array([0.62, 0.64, 0.66]) * cloud
    horizon = np.array([0.75, 0.82, 0.92]) * (1 - cloud) + np.array([0.78, 0.78, 0.8]) * cloud
    t = np.sqrt(np.clip(elev, 0, 1))[..., None]
    sky = horizon * (1 - t) + zenith * t
    # Below the horizon (beyond the ground plane): hazy distance.
    below = elev < 0
    sky[below] = horizon * 0.7
    clouds = _cloud_field(rays, cfg.cloud_seed)
    cover = np.clip((clouds - (0.6 - 1.4 * cloud)) * 2.0, 0, 1)[..., None]
    cloud_col = np.array([0.85, 0.85, 0.87]) * (0.6 + 0.4 * (1 - cloud))
    sky = sky * (1 - cover) + cloud_col * cover
    cosang = np.clip(rays @ to_sun, -1, 1)
    ang = np.degrees(np.arccos(cosang))
    clear = 1 - 0.85 * cloud
    halo = (1.6 * np.exp(-ang / 6.0) + 0.35 * np.exp(-ang / 25.0)) * clear * cfg.sun_intensity
    disc = (ang < 0.8) * 4.0 * clear**3
    sky = sky * cfg.sky_brightness + (halo + disc)[..., None] * sun_rgb
    return sky


def apply_sensor(
    scene_rgb: np.ndarray,
    background: np.ndarray,
    sky: np.ndarray | None,
    cfg: FrameConfig,
    sun_uv: tuple[float, float] | None,
    sun_angle_deg: float,
) -> np.ndarray:
    """Composite the sky and apply the sensor model; returns the camera's uint8 RGB image.

    scene_rgb: MuJoCo's render (uint8); background: (H, W) bool, pixels no geom covers;
    sun_uv: the sun's pixel position (may lie outside the image) or None when behind the camera.

    The same as :func:`finish_sensor` on :func:`sky_linear` and :func:`glare_image` (which
    need only the camera's pose, not the render).  What depends
    only on the config and the image size (the sensor noise of ``noise_seed``, exposure and
    vignetting, the output curve) is computed once and kept for the frames that follow (an
    episode's frames share one config); the image is the same either way.
    """
    h, w = scene_rgb.shape[:2]
    return finish_sensor(scene_rgb, background, None if sky is None else sky_linear(sky),
                         glare_image(cfg, h, w, sun_uv, sun_angle_deg), cfg)


def sky_linear(sky: np.ndarray) -> np.ndarray:
    """The sky in linear light (``sky_image`` upsampled, clipped at 0, to the power 2.2)."""
    sky_lin = np.clip(sky, 0, None)
    np.power(sky_lin, 2.2, out=sky_lin)
    return sky_lin


def glare_image(cfg: FrameConfig, h: int, w: int, sun_uv: tuple[float, float] | None,
                sun_angle_deg: float) -> np.ndarray | None:
    """Veiling glare, (H, W, 3) float32 in linear light, or None: scattered sunlight in the
    lens when the sun is in or near the view."""
    clear = 1 - 0.85 * cfg.cloud_cover
    if not (sun_angle_deg < 60 and clear > 0.2):
        return None
    veil = 0.25 * clear * cfg.sun_intensity * np.exp(-sun_angle_deg / 20.0)
    glare = np.full((h, w), veil, dtype=np.float32)
    if sun_uv is not None:
        yy, xx = _grid(h, w)
        dist = np.hypot(xx - sun_uv[0], yy - sun_uv[1])
        glare += (0.8 * clear * np.exp(-dist / 40.0)).astype(np.float32)
    # the glare's tint, channel by channel (the same float32 products as broadcasting the
    # tint over a trailing axis, in a fifth of the time)
    return cv2.merge([glare * t for t in _GLARE_TINT])


def finish_sensor(scene_rgb: np.ndarray, background: np.ndarray, sky_lin: np.ndarray | None,
                  glare: np.ndarray | None, cfg: FrameConfig) -> np.ndarray:
    """:func:`apply_sensor` from its sky in linear light (:func:`sky_linear`, or None: no
    sky) and its glare (:func:`glare_image`)."""
    if scene_rgb.dtype == np.uint8:
        lin = cv2.LUT(np.ascontiguousarray(scene_rgb), _TO_LINEAR)  # _TO_LINEAR[rgb], faster
    else:
        lin = _TO_LINEAR[scene_rgb]
    h, w = lin.shape[:2]
    if sky_lin is not None:
        if sky_lin.dtype == lin.dtype:
            mask = np.ascontiguousarray(background, dtype=bool).view(np.uint8)
            lin = cv2.copyTo(sky_lin, mask, lin)  # in place, where the mask is set
        else:
            np.copyto(lin, sky_lin, where=background[..., None])
    if cfg.vignetting > 0:
        lin *= _exposure_map(h, w, float(cfg.exposure_ev), float(cfg.vignetting), lin.shape[2])
    else:
        lin *= np.float32(2.0**cfg.exposure_ev)
    if glare is not None:
        lin += glare
    # Photon (shot) noise, variance shot_noise x signal, and read noise of read_noise / 255,
    # in linear units of full scale.
    noise = np.clip(lin, 0, None)
    noise *= float(cfg.shot_noise)
    noise += (float(cfg.read_noise) / 255.0) ** 2
    np.sqrt(noise, out=noise)  # sigma
    noise *= _standard_normal(int(cfg.noise_seed), lin.shape)
    lin += noise
    if cfg.blur_sigma_px > 0.05:
        lin = cv2.GaussianBlur(lin, (0, 0), cfg.blur_sigma_px)
    # Output gamma through a lookup table on 4096 levels.
    np.clip(lin, 0, 1, out=lin)
    lin *= 4095
    lin += 0.5
    return np.take(_gamma_lut(float(cfg.gamma)), lin.astype(np.int32))


_TO_LINEAR = np.power(np.arange(256, dtype=np.float32) / 255.0, 2.2).astype(np.float32)
_GLARE_TINT = tuple(np.float32(t) for t in (1.0, 0.97, 0.9))  # scattered sunlight, warm


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@functools.lru_cache(maxsize=4)
def _grid(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    return _frozen(yy), _frozen(xx)


@functools.lru_cache(maxsize=4)
def _exposure_map(h: int, w: int, exposure_ev: float, vignetting: float,
                  channels: int) -> np.ndarray:
    """The exposure gain times the vignetting falloff, (H, W, channels) float32."""
    gain = np.float32(2.0**exposure_ev)
    yy, xx = _grid(h, w)
    r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    return _frozen(np.repeat((gain * (1 - vignetting * r2))[..., None], channels, axis=2))


@functools.lru_cache(maxsize=2)
def _standard_normal(seed: int, shape: tuple[int, ...]) -> np.ndarray:
    """The sensor's noise field of ``seed``: the one draw of ``default_rng(seed)``."""
    return _frozen(np.random.default_rng(seed).standard_normal(shape, dtype=np.float32))


@functools.lru_cache(maxsize=8)
def _gamma_lut(gamma: float) -> np.ndarray:
    return _frozen((np.power(np.arange(4096) / 4095.0, gamma / 2.2) * 255 + 0.5)
                   .astype(np.uint8))
