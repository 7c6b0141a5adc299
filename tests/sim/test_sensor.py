"""The sensor model and the sky against their straightforward forms: the same bytes, whether
the per-config parts are computed afresh or kept from an earlier frame."""

import cv2
import numpy as np
import pytest

from sim import sensor
from sim.config import GenerationOptions, frame_rng, sample_frame
from sim.sensor import apply_sensor, pixel_rays, sky_image

H, W = 240, 320


def _reference_sensor(scene_rgb, background, sky, cfg, sun_uv, sun_angle_deg):
    """apply_sensor as first written: every step computed from the config on every frame."""
    rng = np.random.default_rng(cfg.noise_seed)
    lin = np.power(np.arange(256, dtype=np.float32) / 255.0, 2.2).astype(np.float32)[scene_rgb]
    if sky is not None:
        lin[background] = np.power(np.clip(sky[background], 0, None), 2.2)
    h, w = lin.shape[:2]
    gain = np.float32(2.0**cfg.exposure_ev)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    if cfg.vignetting > 0:
        r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
        lin *= (gain * (1 - cfg.vignetting * r2))[..., None]
    else:
        lin *= gain
    clear = 1 - 0.85 * cfg.cloud_cover
    if sun_angle_deg < 60 and clear > 0.2:
        veil = 0.25 * clear * cfg.sun_intensity * np.exp(-sun_angle_deg / 20.0)
        glare = np.full((h, w), veil, dtype=np.float32)
        if sun_uv is not None:
            dist = np.hypot(xx - sun_uv[0], yy - sun_uv[1])
            glare += (0.8 * clear * np.exp(-dist / 40.0)).astype(np.float32)
        lin += glare[..., None] * np.array([1.0, 0.97, 0.9], dtype=np.float32)
    sigma = np.sqrt(np.clip(lin, 0, None) * cfg.shot_noise + (cfg.read_noise / 255.0) ** 2)
    lin = lin + sigma * rng.standard_normal(lin.shape, dtype=np.float32)
    if cfg.blur_sigma_px > 0.05:
        lin = cv2.GaussianBlur(lin, (0, 0), cfg.blur_sigma_px)
    idx = (np.clip(lin, 0, 1) * 4095 + 0.5).astype(np.int32)
    lut = (np.power(np.arange(4096) / 4095.0, cfg.gamma / 2.2) * 255 + 0.5).astype(np.uint8)
    return lut[idx]


def _reference_rays(K, R, width, height):
    u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    d = np.stack([x, y, np.ones_like(x)], axis=-1) @ R.T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _reference_clouds(rays, seed):
    rng = np.random.default_rng(seed)
    acc = np.zeros(rays.shape[:2])
    for octave in range(4):
        freq = 3.0 * 2.0**octave
        for _ in range(3):
            w = rng.normal(size=3)
            w /= np.linalg.norm(w)
            acc += np.sin(freq * rays @ w + rng.uniform(0, 2 * np.pi)) / 2.0**octave
    return acc / 3.0


def _inputs(rng):
    rgb = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
    background = np.zeros((H, W), bool)
    background[: rng.integers(0, H), :] = True  # sky above, scene below
    sky = rng.uniform(-0.1, 2.5, size=(H, W, 3)).astype(np.float32)
    return rgb, background, sky


@pytest.mark.parametrize("set_name", ["A", "B"])
def test_sensor_is_the_straightforward_model(set_name):
    rng = np.random.default_rng(5)
    for i in range(16):
        cfg = sample_frame(frame_rng(3, set_name, i), set_name, GenerationOptions(), 4, 6)
        if i % 4 == 0:
            cfg.vignetting = 0.0
        rgb, background, sky = _inputs(rng)
        # the sun's position as the frame maker gives it (numpy floats), none, or far off
        sun_uv = [(np.float64(rng.uniform(-200, 500)), np.float64(rng.uniform(-200, 400))),
                  None][i % 2]
        angle = float(rng.uniform(0, 90))
        want = _reference_sensor(rgb, background, sky, cfg, sun_uv, angle)
        for _ in range(2):  # afresh, then with the config's parts kept
            got = apply_sensor(rgb, background, sky, cfg, sun_uv, angle)
            assert got.dtype == np.uint8 and np.array_equal(got, want), i
        assert np.array_equal(apply_sensor(rgb, background, None, cfg, sun_uv, angle),
                              _reference_sensor(rgb, background, None, cfg, sun_uv, angle))


def test_sky_is_the_straightforward_sky():
    rng = np.random.default_rng(8)
    K = np.array([[52.0, 0, 39.5], [0, 52.0, 29.5], [0, 0, 1]])
    for i in range(6):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        for _ in range(2):
            rays = pixel_rays(K, q, 80, 60)
            assert np.array_equal(rays, _reference_rays(K, q, 80, 60))
        cfg = sample_frame(frame_rng(4, "A", i), "A", GenerationOptions(), 4, 6)
        to_sun = rng.normal(size=3)
        to_sun /= np.linalg.norm(to_sun)
        sky = sky_image(rays, cfg, to_sun, np.array([1.0, 0.9, 0.8]))
        assert np.array_equal(sensor._cloud_field(rays, cfg.cloud_seed),
                              _reference_clouds(rays, cfg.cloud_seed))
        assert sky.shape == (60, 80, 3) and np.isfinite(sky).all()
