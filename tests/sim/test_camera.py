"""The camera as a module (sim.camera): each phenomenon is there and can fail; the labels and
the mask do not see it."""

import dataclasses

import cv2
import gymnasium as gym
import numpy as np
import pytest

import sim
from conventions import Intrinsics
from sim import camera as cam
from sim.config import GenerationOptions, frame_rng, sample_frame
from sim.frames import camera_buckets, wet_albedo

F_PX = Intrinsics(320, 240, 60.0).f
GEOMETRY = ("has_wire", "theta_deg", "lambda_px", "wire_width_px", "depth_m",
            "visible_wire_px", "range_m", "range_fan_m")


# ------------------------------------------------------------------ the module's numbers
def test_the_lens_and_sensor_give_the_intrinsics():
    """A 2.5 mm lens on 12 µm output pixels (the OV7725's 6 µm, two to a pixel) is the
    project's f = 207.85 px within the lens's tolerance; fovy 59.9 degrees."""
    assert cam.focal_length_m(F_PX) == pytest.approx(cam.LENS_FOCAL_NOMINAL_M, rel=0.01)
    height_m = cam.SENSOR_ACTIVE_PX[1] * cam.SENSOR_PIXEL_M
    fovy = 2 * np.degrees(np.arctan(height_m / 2 / cam.LENS_FOCAL_NOMINAL_M))
    assert fovy == pytest.approx(60.0, abs=0.2)
    assert cam.T_MIN_S == pytest.approx(1 / 15300) and cam.T_MAX_S == pytest.approx(1 / 30)
    assert cam.GAIN_MAX == pytest.approx(31.62, abs=0.01)
    assert cam.SATURATION_SPEED == pytest.approx(77, abs=1)


def test_circle_of_confusion_is_the_thin_lens_formula():
    f, N, s = cam.focal_length_m(F_PX), 2.0, 0.2
    for d in (0.05, 0.12, 0.2, 0.3, 10.0):
        c_m = f * f * abs(d - s) / (N * d * (s - f))  # on the sensor
        assert cam.coc_px(d, s, F_PX, N) == pytest.approx(c_m / cam.OUTPUT_PIXEL_M, rel=1e-9)
    assert cam.coc_px(0.2, 0.2, F_PX) == 0.0
    assert cam.coc_px(np.inf, 0.2, F_PX) == pytest.approx(F_PX * f / N / (s - f))
    z = np.array([[0.05, 0.12, np.inf]], np.float32)
    var = cam.defocus_sigma2(z, s, F_PX, N, 0.3)
    assert var == pytest.approx(cam.coc_px(z, s, F_PX, N) ** 2 / 8 + 0.09, rel=1e-5)


def _edge_width(img: np.ndarray) -> float:
    """The spread (standard deviation, px) of a vertical step edge's derivative, middle row:
    the blur's width."""
    row = img[img.shape[0] // 2, :, 0].astype(float)
    d = np.diff(row)
    d /= d.sum()
    x = np.arange(len(d))
    mean = (x * d).sum()
    return float(np.sqrt(max(((x - mean) ** 2 * d).sum(), 0.0)))


def test_defocus_grows_with_the_distance_from_the_focus():
    """A synthetic depth map in, the blur's width out: wider the farther the depth from the
    focus distance; a near layer's blur spreads over what is behind it."""
    h, w = 60, 200
    img = np.zeros((h, w, 3), np.float32)
    img[:, w // 2:] = 1.0
    widths = []
    for d in (0.2, 0.12, 0.05, 0.025):
        z = np.full((h, w), d, np.float32)
        out = cam.defocus(img, cam.defocus_sigma2(z, 0.2, F_PX, 2.0, 0.0), z)
        widths.append(_edge_width(out))
    assert widths[0] < 0.1 and all(a < b for a, b in zip(widths, widths[1:], strict=False))
    # the blur is the disc's: sigma = c / (2 sqrt 2), to the layers' factor of sqrt 2
    c = cam.coc_px(0.025, 0.2, F_PX)
    assert widths[-1] == pytest.approx(c / (2 * np.sqrt(2)), rel=0.3)
    # a blurred near half over a sharp far one: the near edge's blur reaches across
    z = np.full((h, w), 10.0, np.float32)
    z[:, w // 2:] = 0.02
    out = cam.defocus(img, cam.defocus_sigma2(z, 10.0, F_PX, 2.0, 0.0), z)
    assert out[h // 2, w // 2 - 3, 0] > 0.05 and out[h // 2, 20, 0] == 0.0


def test_motion_displacement_is_exact_for_a_rotation_and_scales_with_depth():
    K = Intrinsics(320, 240, 60.0).K
    depth = np.full((240, 320), 0.2, np.float32)
    T = np.eye(4)
    T[:3, :3] = cam.rotation_from_vector([0.0, 0.01, 0.0])  # a pan of 10 mrad
    d = cam.motion_displacement(K, depth, T)
    # at the principal point a pan by a moves the image by f tan(a)
    assert d[119, 159, 0] == pytest.approx(F_PX * np.tan(0.01) * 1, rel=2e-3)
    assert np.allclose(cam.motion_displacement(K, depth * 10, T), d, atol=1e-4)
    T = np.eye(4)
    T[0, 3] = 0.001  # 1 mm sideways: 1/z
    near = cam.motion_displacement(K, depth, T)
    far = cam.motion_displacement(K, depth * 2, T)
    assert near[119, 159, 0] == pytest.approx(F_PX * 0.001 / 0.2, rel=1e-3)
    assert far[119, 159, 0] == pytest.approx(near[119, 159, 0] / 2, rel=1e-3)
    assert cam.motion_bound_px(T, F_PX, 0.2) >= np.abs(near).max()


def test_motion_blur_smears_along_the_path():
    img = np.zeros((40, 80, 3), np.float32)
    img[:, 40] = 1.0
    disp = np.zeros((40, 80, 2), np.float32)
    disp[..., 0] = 8.0
    out = cam.motion_blur(img, disp)
    row = out[20, :, 0]
    assert row.sum() == pytest.approx(1.0, rel=1e-3)  # the light is kept
    assert (row > 0.05).sum() >= 7 and row[32:41].sum() == pytest.approx(1.0, abs=0.02)


def test_motion_blur_paths_start_at_their_offset():
    img = np.zeros((40, 80, 3), np.float32)
    img[:, 40] = 1.0
    disp = np.zeros((40, 80, 2), np.float32)
    disp[..., 0] = 8.0
    offset = np.zeros_like(disp)
    offset[..., 0] = -8.0
    row = cam.motion_blur(img, disp, offset=offset)[20, :, 0]
    assert row.sum() == pytest.approx(1.0, rel=1e-3)
    assert row[40:49].sum() == pytest.approx(1.0, abs=0.02)  # from p - 8 to p: the other side


def test_jpeg_is_opencvs_encoder():
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.integers(0, 256, (240, 320, 3), dtype=np.uint8), (0, 0), 2)
    for q in (60, 80, 95):
        ok, buf = cv2.imencode(".jpg", img[..., ::-1].copy(), [cv2.IMWRITE_JPEG_QUALITY, q])
        want = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
        got = cam.jpeg(img, q)
        assert np.array_equal(got, want) and not np.array_equal(got, img)
    assert np.abs(cam.jpeg(img, 60).astype(int) - img).mean() > \
        np.abs(cam.jpeg(img, 95).astype(int) - img).mean()


def test_standard_normals_are_normal_and_fresh():
    rng = np.random.default_rng(3)
    a = cam.standard_normals(rng, (240, 320, 3))
    b = cam.standard_normals(rng, (240, 320, 3))
    assert a.dtype == np.float32 and not np.array_equal(a, b)
    assert abs(float(a.mean())) < 0.01 and float(a.std()) == pytest.approx(1.0, abs=0.01)
    assert np.array_equal(a, cam.standard_normals(np.random.default_rng(3), (240, 320, 3)))


def test_exposure_is_time_first_then_gain_within_limits():
    unit = cam.exposure_scale(100.0)
    assert cam.split_exposure(unit * 1e-3, unit).gain == 1.0
    e = cam.split_exposure(unit * cam.T_MAX_S * 4, unit)
    assert e.time_s == pytest.approx(cam.T_MAX_S) and e.gain == pytest.approx(4.0)
    e = cam.split_exposure(unit * cam.T_MAX_S * 1000, unit)
    assert e.gain == pytest.approx(cam.GAIN_MAX)  # the ceiling
    e = cam.split_exposure(unit * cam.T_MIN_S / 10, unit)
    assert e.time_s == pytest.approx(cam.T_MIN_S) and e.scale > unit * cam.T_MIN_S / 10


def _scene(seed=0):
    rng = np.random.default_rng(seed)
    return (rng.random((240, 320, 3)) * 0.2 + 0.05).astype(np.float32)


def test_the_meter_inverts_and_saturation_clips():
    m = cam.Meter(_scene(), None, 1.0)
    for luma in (60.0, 112.0, 200.0):
        assert m.yavg(m.scale_for(luma, tol_ev=1e-4)) == pytest.approx(luma, abs=0.3)
    assert m.yavg(1e9) == pytest.approx(255.0) and m.saturated(1e9) == 1.0
    assert m.saturated(1.0) == 0.0


def test_the_aec_lags_a_step_and_settles_in_its_stable_region():
    bright, dark = _scene(), _scene() / 8  # the light falls by 3 stops
    m_b, m_d = cam.Meter(bright, None, 1.0), cam.Meter(dark, None, 1.0)
    unit = cam.exposure_scale(0.5)
    ae = cam.AutoExposure(m_b.scale_for(cam.band_luma(0.0)), unit)
    lumas = [m_d.yavg(ae.frame(m_d).scale) for _ in range(60)]
    assert lumas[0] < cam.VPT_LOW and lumas[1] < cam.VPT_LOW  # two frames' latency
    settled = next(k for k, y in enumerate(lumas) if cam.AEB <= y <= cam.AEW)
    assert 4 <= settled <= 40
    assert all(cam.AEB - 2 <= y <= cam.AEW + 2 for y in lumas[settled:])


def test_a_still_frames_aec_is_a_moved_camera_s():
    m = cam.Meter(_scene(), None, 1.0)
    unit = cam.exposure_scale(0.5)
    fresh = cam.still_exposure(m, unit, 0.0, 2.0, 0)  # just moved from a 2-stop darker view
    assert cam.ae_error_ev(m, fresh) == pytest.approx(2.0, abs=0.05)
    later = cam.still_exposure(m, unit, 0.0, 2.0, 20)
    assert abs(cam.ae_error_ev(m, later)) < 0.5  # followed
    settled = cam.still_exposure(m, unit, 0.5, 0.0, 0)  # settled, half way up the region
    assert cam.AEB <= m.yavg(settled.scale) <= cam.AEW


def test_flare_ghosts_lie_on_the_line_through_the_sun_and_the_centre():
    ghosts = cam.flare_ghosts(240, 320, (250.0, 60.0), 1e5, 0.04, seed=3)
    assert ghosts is not None and ghosts.max() > 0
    v, u = np.nonzero(ghosts[..., 1] > 0.5 * ghosts[..., 1].max())
    cu, cv = 159.5, 119.5
    # every bright ghost pixel near the line through (cu, cv) and the sun
    direction = np.array([250.0 - cu, 60.0 - cv]) / np.hypot(250.0 - cu, 60.0 - cv)
    off = np.abs((u - cu) * direction[1] - (v - cv) * direction[0])
    radii = max(r for _, r, _ in cam.lens_ghosts(3))
    assert off.max() <= radii + 2
    assert cam.flare_ghosts(240, 320, (2000.0, 60.0), 1e5, 0.04, seed=3) is None


def test_a_dirty_window_lights_up_towards_the_sun():
    lin = np.full((240, 320, 3), 0.1, np.float32)
    cos = np.full((30, 40), 0.2, np.float32)
    cos[:, 30:] = 0.99  # the sun off the right edge
    clean = lin.copy()
    cam.scatter(clean, 0.0, 5, cos, 2.0, 0.0, None, 0.0, 0.0, 0.0)
    assert np.allclose(clean, 0.1)
    dirty = lin.copy()
    cam.scatter(dirty, 0.1, 5, cos, 2.0, 0.0, None, 0.0, 0.0, 0.0)
    assert dirty[:, 280:].mean() > 1.2 * dirty[:, :120].mean()


def test_veiling_glare_lifts_the_shadows_and_rings_the_sun():
    """The lens spreads ``g`` of all the light evenly (the image's own, and a sun's) and
    around the sun a halo falling as r^-3."""
    lin = np.zeros((240, 320, 3), np.float32)
    lin[100:110, 100:110] = 10.0
    out = lin.copy()
    cam.scatter(out, 0.0, 1, None, 0.0, 0.02, (250.0, 60.0), 1e5, 0.0, 0.0)
    total = 10.0 * 100
    dark = out[200:, :50]
    assert dark.min() > 0.0  # the veil reaches the darkest corner
    near, far = out[60, 255, 0], out[60, 300, 0]  # 5 and 50 px from the sun
    assert near > 10 * far > 0
    # the patch keeps 98 % and gains the veil (the halo is negligible 150 px off)
    assert out[105, 105, 0] == pytest.approx(10.0 * 0.98 + 0.02 * total / (240 * 320), rel=0.01)


def test_wet_surfaces_are_darker():
    a = np.array([0.05, 0.3, 0.8])
    wet = wet_albedo(a)
    assert (wet < a).all() and (wet / a)[0] < (wet / a)[2]  # dark ones darken most


def test_buckets():
    assert camera_buckets(0.5, 0.2, 0.0) == {"blur_bucket": "<1px", "defocus_bucket": "<0.5px",
                                             "exposure_bucket": "ok"}
    b = camera_buckets(5.0, 1.5, -1.0)
    assert b == {"blur_bucket": ">=3px", "defocus_bucket": ">=1px", "exposure_bucket": "under"}
    assert camera_buckets(2.0, 0.7, 0.9)["exposure_bucket"] == "over"


# ------------------------------------------------------------------ still frames
def _find(maker, set_name, want, seed=40, n=300):
    for i in range(n):
        cfg = maker.sample(frame_rng(seed, set_name, i), set_name)
        if want(cfg):
            return cfg
    raise AssertionError("no such frame")


def test_labels_and_mask_do_not_see_the_camera(maker):
    """The same frame with every camera effect and without: the same labels and mask."""
    for i in range(4):
        cfg = maker.sample(frame_rng(8, "A", i), "A")
        plain = dataclasses.replace(
            cfg, jpeg_quality=100, glare_fraction=0.0, lens_reflectance=0.0, window_haze=0.0,
            window_drops=0, cam_velocity=[0.0] * 6, shot_noise=0.0, read_noise=0.0,
            ae_step_ev=0.0, focus_m=1e3)
        a, b = maker.make(cfg), maker.make(plain)
        assert {k: a.labels[k] for k in GEOMETRY} == {k: b.labels[k] for k in GEOMETRY}
        assert np.array_equal(a.mask, b.mask) and not np.array_equal(a.image, b.image)


def test_an_over_exposed_sun_saturates(maker):
    cfg = _find(maker, "B", lambda c: c.backlight and c.sun_elevation_deg > 20
                and c.sun_transmittance > 0.9 and c.backlight_offset_deg < 20)
    cfg = dataclasses.replace(cfg, jpeg_quality=100, ae_step_ev=0.0, ae_frames=0,
                              window_drops=0)
    f = maker.make(cfg)
    T = maker.camera_pose_cv()
    s = T[:3, :3].T @ maker.scene.sun_direction
    intr = maker.scene.intrinsics
    u, v = intr.cu + intr.f * s[0] / s[2], intr.cv + intr.f * s[1] / s[2]
    assert 2 <= u < 318 and 2 <= v < 238, "the sun is in view"
    patch = f.image[int(v) - 1:int(v) + 2, int(u) - 1:int(u) + 2]
    if f.labels["sun_flux_px"] > 0:  # not behind the wire or the gripper
        assert patch.min() >= 250
        assert f.labels["saturated_fraction"] > 0


def test_motion_blur_grows_with_the_camera_speed(maker):
    cfg = _find(maker, "A", lambda c: c.sun_elevation_deg < 0 and c.has_wire_intended)
    blur, sharp = [], []
    for rate in (0.0, 0.3, 1.0):
        c = dataclasses.replace(cfg, cam_velocity=[0.0, 0.0, 0.0, 0.0, rate, 0.0],
                                jpeg_quality=100, shot_noise=0.0, read_noise=0.0)
        f = maker.make(c)
        blur.append(f.labels["motion_blur_px"])
        gray = f.image.astype(np.float32).mean(axis=2)
        sharp.append(float(np.abs(np.diff(gray, axis=1)).mean()))
    assert blur[0] == 0.0 and blur[0] < blur[1] < blur[2]
    assert blur[2] == pytest.approx(F_PX * 1.0 * f.labels["exposure_s"], rel=0.2)
    assert sharp[0] > sharp[1] > sharp[2]


def test_a_vibrating_wire_blurs_across_its_sweep_and_nowhere_else(maker):
    """At dusk (a long exposure) a wire vibrating 8 mm at 40 Hz sweeps its whole peak to peak
    during the exposure: its image smears over the sweep, and nothing else in the frame moves
    (the camera is still)."""
    cfg = _find(maker, "A", lambda c: c.sun_elevation_deg < 0 and c.has_wire_intended
                and c.obstacle == "none")
    base = dataclasses.replace(cfg, cam_velocity=[0.0] * 6, jpeg_quality=100, shot_noise=0.0,
                               read_noise=0.0, tilt_deg=35.0)
    still = maker.make(base)
    moving = maker.make(dataclasses.replace(base, vibration_hz=40.0, vibration_amplitude_mm=8.0,
                                            vibration_phase_deg=0.0))
    assert moving.labels["exposure_s"] >= 0.025  # a whole period
    assert still.labels["wire_sweep_px"] == 0.0 and still.labels["motion_blur_px"] == 0.0
    sweep = moving.labels["wire_sweep_px"]
    assert sweep > 6 and moving.labels["motion_blur_px"] == sweep
    assert moving.labels["lambda_px"] == still.labels["lambda_px"]  # at its rest now
    assert moving.labels["wire_speed_mps"] == pytest.approx(2 * np.pi * 40 * 0.008, rel=1e-3)
    diff = np.abs(moving.image.astype(int) - still.image.astype(int)).max(axis=2)
    side = 2 * int(np.ceil(sweep)) + 17  # the sweep either way and JPEG's 8 x 8 blocks
    near = cv2.dilate(still.mask, np.ones((side, side), np.uint8)) > 0
    assert diff[~near].max() <= 2
    assert diff[still.mask > 0].mean() > 10
    # the smear reaches past the wire's edges into what lies behind it
    beyond = (diff > 10) & (cv2.dilate(still.mask, np.ones((3, 3), np.uint8)) == 0)
    assert beyond.sum() > 0.1 * (still.mask > 0).sum()


def test_a_wet_wire_shows_drops_under_it(maker):
    cfg = _find(maker, "A", lambda c: c.wet and c.has_wire_intended and c.obstacle == "none")
    cfg = dataclasses.replace(cfg, window_drops=0, jpeg_quality=100, shot_noise=0.0,
                              read_noise=0.0)
    wet = maker.make(cfg)
    dry = maker.make(dataclasses.replace(cfg, wet=False))
    on_wire = wet.mask > 0
    diff = wet.image.astype(int).sum(axis=2) - dry.image.astype(int).sum(axis=2)
    # bright spots on the wire (drops), the rest of the wire darker (the water film)
    assert (diff[on_wire] > 30).sum() >= 5
    assert np.median(diff[on_wire]) <= 0


def test_still_frames_record_the_camera(maker):
    cfg = maker.sample(frame_rng(2, "B", 1), "B")
    f = maker.make(cfg)
    for k in ("exposure_s", "gain", "ae_error_ev", "yavg", "motion_blur_px", "defocus_px",
              "coc_sky_px", "blur_bucket", "defocus_bucket", "exposure_bucket", "weather",
              "wire_sun_shadowed", "saturated_fraction"):
        assert k in f.labels
    assert cam.T_MIN_S <= f.labels["exposure_s"] <= cam.T_MAX_S
    assert f.labels["defocus_px"] == pytest.approx(
        cam.coc_px(f.labels["depth_m"], cfg.focus_m, F_PX), abs=1e-3)
    row = cfg.row()
    for k in ("wet", "visibility_m", "focus_m", "jpeg_quality", "cam_velocity", "cloud_tau",
              "sun_transmittance", "glare_fraction", "window_haze", "ae_step_ev"):
        assert k in row


def test_config_draws_keep_the_scene_of_a_seed():
    """The draws added for the light and the camera come after all the others: a seed's scene,
    wire and camera placement are what they were before them (set A, seed 5, frames 0 to 2 as
    the generator wrote them then)."""
    before = [(-8.23328, -14.8374, -21.0069, -0.210577, 1871023414, 1.02747, 1868500831),
              (-44.088, -12.751, 59.4116, -0.229605, 2113106965, 0.973351, 2113160168),
              (-33.8644, 8.85415, -1.40318, -0.069849, 1166875465, 0.941699, 1856958055)]
    for i, want in enumerate(before):
        c = sample_frame(frame_rng(5, "A", i), "A", GenerationOptions(), 4, 0)
        got = (c.view_psi_deg, c.tilt_deg, c.target_theta_deg, c.look_x_m, c.noise_seed,
               c.gamma, c.cloud_seed)
        assert got == pytest.approx(want, rel=1e-5)


# ------------------------------------------------------------------ the env
@pytest.fixture(scope="module")
def env():
    e = gym.make(sim.ENV_ID).unwrapped
    yield e
    e.close()


def test_env_noise_is_fresh_every_frame_and_the_episode_repeats(env):
    zero = np.zeros(env.action_space.shape, np.float32)

    def play(seed):
        obs, info = env.reset(seed=seed)
        frames, cams = [obs["image"]], [info["camera"]]
        for _ in range(3):
            obs, *_, info = env.step(zero)
            frames.append(obs["image"])
            cams.append(info["camera"])
        return frames, cams

    a, ca = play(7)
    b, cb = play(7)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True)) and ca == cb
    # the sensor's noise field differs between the frames of one episode
    fm, cfg = env._maker, env._cfg
    T = fm.camera_pose_cv()
    n0 = fm._sky_and_glare(cfg, T, 0)["noise"]
    n1 = fm._sky_and_glare(cfg, T, 1)["noise"]
    assert not np.array_equal(n0, n1)
    assert np.array_equal(n0, fm._sky_and_glare(cfg, T, 0)["noise"])
    for c in ca:
        for k in ("exposure_s", "gain", "ae_error_ev", "motion_blur_px", "defocus_px",
                  "cam_speed_mps", "cam_rate_radps", "exposure_bucket"):
            assert k in c


def test_env_auto_exposure_lags_a_step_of_brightness(env, monkeypatch):
    """Settled on a still scene, the light then falls two stops (a cloud over the sun): the
    exposure takes a few frames to follow (the AEC doubles it a sensor frame, two frames
    late), overshoots a little, and settles in its stable region."""
    zero = np.zeros(env.action_space.shape, np.float32)
    env.reset(seed=12)
    for _ in range(30):
        env.step(zero)
    assert abs(env.step(zero)[4]["camera"]["ae_error_ev"]) < 0.3
    original = cam.exposure_scale
    monkeypatch.setattr(cam, "exposure_scale", lambda e, n=2.0: 0.25 * original(e, n))
    errors = [env.step(zero)[4]["camera"]["ae_error_ev"] for _ in range(30)]
    assert errors[0] < -1.5 and errors[1] < -0.5  # two control steps behind
    settled = next(k for k, e in enumerate(errors) if abs(e) < 0.3)
    assert 2 <= settled <= 10
    assert max(errors) > 0  # past the target before it settles back
    assert max(abs(e) for e in errors[settled:]) < 0.3


def test_env_motion_blur_follows_the_camera(env):
    env.reset(seed=14)
    fast = env.action_from_velocity(env.velocity_limit * 0.8 * np.array([1, 0, 0, 0, 0, 0]))
    info = env.step(fast)[4]
    info = env.step(fast)[4]
    c = info["camera"]
    assert c["cam_rate_radps"] > 0.1
    expected = c["cam_rate_radps"] * c["exposure_s"] * F_PX
    assert c["motion_blur_px"] <= 3 * expected + 0.05


def test_per_pixel_factors_give_numpys_values():
    # the row-wise layouts give the broadcast products' float32 values, element for element,
    # also on a slice of a larger image (the defocus's regions)
    rng = np.random.default_rng(3)
    img = rng.random((40, 50, 3), dtype=np.float32)
    a = rng.random((60, 70), dtype=np.float32)[5:45, 10:60]
    rgb = rng.random(3).astype(np.float32)
    rep = cam.per_pixel(a)
    assert rep.shape == (40, 50, 3) and rep.flags.c_contiguous
    np.testing.assert_array_equal(img * rep, img * a[..., None])
    np.testing.assert_array_equal(cam.times_rgb(img, rgb), img * rgb)
    np.testing.assert_array_equal(cam.times_rgb(rep, rgb), a[..., None] * rgb)
    one_row = cam.per_pixel(a[:1])
    assert one_row.shape == (1, 50, 3)
    np.testing.assert_array_equal(one_row[0, :, 2], a[0])
