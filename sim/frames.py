"""One labelled camera frame from one :class:`~sim.config.FrameConfig`.

:class:`FrameMaker` owns a scene and its renderer: it applies the config, puts the camera where
the config asks (by moving the arm's base with the arm in a randomised posture), renders colour,
depth and segmentation, composites the sky, runs the camera model (:mod:`sim.sensor`,
:mod:`sim.camera`: optics, auto-exposure, motion blur, sensor, JPEG) and computes the labels of
docs/CONVENTIONS.md §1 and §3 from the camera's pose and intrinsics and the wire's axis; the
camera's state (exposure, gain, the auto-exposure's error, blur) is recorded beside them.

A still frame's auto-exposure is that of a camera that has just moved (the config's drawn
history, :func:`sim.camera.still_exposure`) and its motion blur that of the config's drawn
camera velocity over the exposure; the env passes its own, frame by frame (``exposure`` and
``motion`` of :meth:`FrameMaker.render_camera`).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import mujoco
import numpy as np

from . import camera as cam
from .config import (
    FrameConfig,
    GenerationOptions,
    clutter_bucket,
    frame_daylight,
    light_bucket,
    sample_frame,
    weather_bucket,
)
from .hanging import draw_still_motion, still_wire_sweep, wire_speed_mps
from .labels import mujoco_to_cv, oracle_label, wire_line_label
from .light import airlight
from .render import FrameRenderer
from .scene import ARM_PREFIX, WIRE_HEIGHT_M, SceneOptions, WireScene, color_temperature_rgb
from .sensor import Shot, expose, optical_image, pixel_rays, sky_image, sun_in_sky, to_linear

__all__ = ["Frame", "FrameMaker", "camera_pose_for", "camera_buckets", "wet_albedo"]

# Lekner and Dorf (1988), "Why some things are darker when wet", Appl. Opt. 27, 1278: a surface of
# albedo A under a water film (n = 1.333) keeps (1 - R_e) A (1 - r_i) / (1 - A r_i) of it, with
# the film's diffuse external reflectance R_e = 0.066 (Fresnel, averaged over a diffuse
# distribution) and its internal reflectance r_i = 1 - (1 - R_e) / n^2.
WATER_N = 1.333
WATER_DIFFUSE_REFLECTANCE = 0.066
WATER_INTERNAL_REFLECTANCE = 1 - (1 - WATER_DIFFUSE_REFLECTANCE) / WATER_N**2
WINDOW_DROP_PX = (8.0, 40.0)  # drops of 0.6 to 3 mm on a window ~8 mm before the lens


def wet_albedo(albedo: np.ndarray) -> np.ndarray:
    """The albedo of a surface under a water film (Lekner and Dorf 1988)."""
    ri = WATER_INTERNAL_REFLECTANCE
    return (1 - WATER_DIFFUSE_REFLECTANCE) * albedo * (1 - ri) / (1 - albedo * ri)


# the wet albedo of each display-encoded texture value
_WET_LUT = np.clip(np.power(wet_albedo(np.power(np.arange(256) / 255.0, 2.2)), 1 / 2.2) * 255
                   + 0.5, 0, 255).astype(np.uint8)


def camera_buckets(motion_blur_px: float, defocus_px: float, ae_error: float) -> dict:
    """Coarse classes of the camera's state for breakdowns: motion blur (px: under 1, 1 to 3,
    3 and more), defocus at the wire (CoC px: under 0.5, 0.5 to 1, 1 and more) and exposure
    (the AE's error: under -0.5 stop under, over 0.5 over, else ok)."""
    blur = "<1px" if motion_blur_px < 1 else ("1-3px" if motion_blur_px < 3 else ">=3px")
    dof = "<0.5px" if defocus_px < 0.5 else ("0.5-1px" if defocus_px < 1 else ">=1px")
    exp = "under" if ae_error < -0.5 else ("over" if ae_error > 0.5 else "ok")
    return {"blur_bucket": blur, "defocus_bucket": dof, "exposure_bucket": exp}


@dataclass
class Frame:
    image: np.ndarray  # (H, W, 3) uint8, as the camera saw it
    mask: np.ndarray  # (H, W) uint8, 255 on visible wire pixels
    labels: dict  # has_wire, theta_deg, lambda_px, wire_width_px, depth_m, ...
    timings: dict = field(default_factory=dict)


def _rot(axis: int, deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def camera_pose_for(cfg: FrameConfig, intr, radius_m: float) -> np.ndarray:
    """The CV-convention camera pose (4x4, world from camera) that ``cfg`` asks for.

    The camera faces the wire from the direction ``view_psi`` around it (0: from below), tilted
    by ``tilt`` along the wire, at the distance that makes the wire ``target_width_px`` wide;
    its roll about the optical axis and its sideways shift are solved (a few secant steps) so
    that the wire's image line has the target θ and λ.  Frames meant to have no wire are then
    panned away by ``away_yaw``.
    """
    L = np.array([cfg.look_x_m, 0.0, WIRE_HEIGHT_M])
    axis_d = np.array([1.0, 0.0, 0.0])
    psi = np.radians(cfg.view_psi_deg)
    z = -np.array([0.0, np.sin(psi), -np.cos(psi)])
    y = np.array([-1.0, 0.0, 0.0])
    x = np.cross(y, z)
    R0 = np.stack([x, y, z], axis=1) @ _rot(0, cfg.tilt_deg)
    depth = intr.f * 2 * radius_m / cfg.target_width_px
    s = depth / np.cos(np.radians(cfg.tilt_deg))

    def pose(roll: float, shift: float) -> np.ndarray:
        R = R0 @ _rot(2, roll)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = L - s * R[:, 2] + shift * R[:, 0]
        return T

    def solve(fn, target: float, x0: float, x1: float) -> float:
        f0, f1 = fn(x0) - target, fn(x1) - target
        for _ in range(6):
            if abs(f1) < 1e-6 or f1 == f0:
                break
            x0, x1, f0 = x1, x1 - f1 * (x1 - x0) / (f1 - f0), f1
            f1 = fn(x1) - target
        return x1

    th = lambda r: wire_line_label(pose(r, 0.0), L, axis_d, radius_m, intr).theta_deg  # noqa: E731
    roll = solve(th, cfg.target_theta_deg, 0.0, 5.0)
    lam = lambda sh: wire_line_label(pose(roll, sh), L, axis_d, radius_m, intr).lambda_px  # noqa: E731
    shift = solve(lam, cfg.target_lambda_px, 0.0, 0.01)
    T = pose(roll, shift)
    if not cfg.has_wire_intended:
        T[:3, :3] = T[:3, :3] @ _rot(1, cfg.away_yaw_deg)
    return T


def wire_texture(cfg: FrameConfig, width: int, height: int, n_strands: int) -> np.ndarray:
    """The wire's colour texture for this frame (height, width, 3) uint8.

    Set A: a dark base with weathering streaks, dark stains, rust and pale oxide; set B: bright
    aluminium with faint drawing marks.  Its u axis runs along the wire, v around the strands.
    """
    rng = np.random.default_rng(cfg.texture_seed)

    def blobs(cells: tuple[int, int]) -> np.ndarray:
        small = rng.random(cells).astype(np.float32)
        return cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)

    g = cfg.wire_gray
    tint = np.array([1.0, 0.95 - 0.05 * cfg.wire_tint, 0.88 - 0.12 * cfg.wire_tint])
    base = np.ones((height, width, 3), np.float32) * g * tint
    streak = blobs((height // 4, 8))  # varies around the wire, slowly along it
    base *= (0.85 + 0.3 * streak)[..., None]
    if cfg.stain_density > 0:
        stain = blobs((6, 48))
        dark = np.clip((stain - (1 - 0.5 * cfg.stain_density)) * 4, 0, 1)
        base *= (1 - 0.6 * dark)[..., None]
        oxide = np.clip((blobs((8, 64)) - (1 - 0.25 * cfg.stain_density)) * 5, 0, 1)
        base = base * (1 - 0.5 * oxide[..., None]) + 0.5 * oxide[..., None] * np.array(
            [0.62, 0.62, 0.58])
    if cfg.rust_amount > 0:
        rust = np.clip((blobs((5, 40)) - (1 - 0.35 * cfg.rust_amount)) * 4, 0, 1)[..., None]
        base = base * (1 - rust) + rust * np.array([0.36, 0.19, 0.08]) * (0.7 + 0.6 * g)
    base *= 1 + 0.08 * (rng.random((height, width, 1), dtype=np.float32) - 0.5)
    # Baked occlusion: the crevices where neighbouring strands touch (a quarter and three
    # quarters around each strand, see sim.wire.strand_mesh) receive little light.
    n = max(1, n_strands)
    psi = 2 * np.pi * ((np.arange(height) + 0.5) / height * n % 1.0)
    ao = 0.15 + 0.85 * np.sqrt(np.clip(np.cos(psi), 0, 1))
    base *= (ao / ao.mean())[:, None, None].astype(np.float32)  # same mean brightness
    out = (np.clip(base, 0, 1) * 255).astype(np.uint8)
    if cfg.wet:  # a water film darkens it (the texture's values are display-encoded)
        out = cv2.LUT(out, _WET_LUT)
    return out


@functools.lru_cache(maxsize=16)
def _window_drops(seed: int, n: int, width: int, height: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = WINDOW_DROP_PX
    out = np.stack([rng.uniform(0, width, n), rng.uniform(0, height, n),
                    np.exp(rng.uniform(np.log(lo), np.log(hi), n))], axis=1)
    out.flags.writeable = False
    return out


def _sub_K(K: np.ndarray, step: int) -> np.ndarray:
    """The intrinsics of every ``step``-th pixel (rows and columns from 0)."""
    out = np.array(K, dtype=float)
    out[:2] /= step
    return out


def window_drops(cfg: FrameConfig, width: int, height: int) -> np.ndarray:
    """The water drops on a wet window: (u, v, radius px) each, fixed for a config."""
    if cfg.window_drops <= 0:
        return np.empty((0, 3))
    return _window_drops(int(cfg.window_seed), int(cfg.window_drops), width, height)


def _run_while(drawing, fn: Callable[[], None] | None) -> None:
    """``fn()`` (if given) while the renderer's future ``drawing`` is being drawn; should it
    raise, the renderer's thread is done with the scene before the error moves on."""
    if fn is None:
        return
    try:
        fn()
    except BaseException:
        drawing.result()
        raise


class FrameMaker:
    """Scene + renderer of one process: ``make(cfg)`` gives a :class:`Frame`."""

    def __init__(self, opts: GenerationOptions | None = None,
                 scene_options: SceneOptions | None = None) -> None:
        self.opts = opts or GenerationOptions()
        #: seconds of the stages of the last :meth:`render_camera`
        self.last_timings: dict[str, float] = {}
        so = scene_options or SceneOptions(width=self.opts.width, height=self.opts.height)
        self.scene = WireScene(so)
        m = self.scene.model
        self.renderer = FrameRenderer(m, so.width, so.height, self.scene.camera_id)
        self._tex_adr = m.tex_adr[self.scene.wire_tex_id]
        self._tex_shape = (m.tex_height[self.scene.wire_tex_id],
                           m.tex_width[self.scene.wire_tex_id])
        # geom id + 1 -> is it the robot's (rigid on the camera: no motion blur in its image)
        arm_bodies = [b for b in range(m.nbody) if m.body(b).name.startswith(ARM_PREFIX)]
        self._robot_lut = np.zeros(m.ngeom + 1, bool)
        self._robot_lut[1:] = np.isin(m.geom_bodyid, arm_bodies)
        ids = np.flatnonzero(self._robot_lut[1:])
        # the robot's geoms are one run of ids (its model is attached whole): two comparisons
        self._robot_range = ((int(ids[0]), int(ids[-1])) if len(ids)
                             and ids[-1] - ids[0] + 1 == len(ids) else None)
        self._wire_lut = np.zeros(m.ngeom + 1, bool)
        self._wire_lut[np.asarray(self.scene.wire_geom_ids, int) + 1] = True
        # what a still frame's vibrating wire moves: its drawn pieces at the look point and
        # its body (the env moves the same pieces by its wire's slide)
        sc = self.scene
        self._wire_bodies = np.append(sc.wire_piece_ids, sc.wire_body_id)

    @property
    def n_arm_joints(self) -> int:
        return len(self.scene.arm_joint_ids)

    def sample(self, rng: np.random.Generator, set_name: str) -> FrameConfig:
        cfg = sample_frame(rng, set_name, self.opts, len(self.scene.options.wire_variants),
                           self.n_arm_joints)
        if self.opts.motion == "hanging":
            draw_still_motion(rng, cfg)  # last: a still frame's draws are the same either way
        return cfg

    def _arm_qpos(self, cfg: FrameConfig) -> np.ndarray:
        sc, m = self.scene, self.scene.model
        q = sc.home_qpos.copy()
        for k, j in enumerate(sc.arm_joint_ids):
            adr = m.jnt_qposadr[j]
            lo, hi = m.jnt_range[j] if m.jnt_limited[j] else (-np.inf, np.inf)
            dq = cfg.arm_dq[k] if k < len(cfg.arm_dq) else 0.0
            span = hi - lo if np.isfinite(hi - lo) else 1.0
            q[adr] = np.clip(q[adr] + dq * min(1.0, span / 2), lo, hi)
        return q

    def apply_world(self, cfg: FrameConfig) -> None:
        """Light, materials, the wire's texture and every body but the arm, from ``cfg`` (the
        haze is the camera's: applied from the depth buffer, :mod:`sim.light`)."""
        sc, m = self.scene, self.scene.model
        sc.apply_world(cfg)
        h, w = self._tex_shape
        tex = wire_texture(cfg, w, h, sc.options.wire_variants[cfg.wire_variant].n_strands)
        m.tex_data[self._tex_adr:self._tex_adr + tex.size] = tex.ravel()
        self.renderer.upload_texture(sc.wire_tex_id)

    def render_camera(self, cfg: FrameConfig, image: bool = True,
                      while_drawing: Callable[[], None] | None = None,
                      exposure: Callable[[cam.Meter, float], cam.Exposure] | None = None,
                      motion: Callable[[float], np.ndarray | None] | None = None,
                      frame_index: int = 0,
                      wire_sweep: Callable[[float], tuple[float, float] | None] | None = None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """The camera's image of the current state: ``(image, geom ids, T_world_camera_cv,
        camera state)``; with ``image`` False only the geom ids are rendered, the image is
        black and the camera state empty.  ``while_drawing()``, if given, runs on this thread
        while the renderer draws (after the sky), and must not change the scene.

        ``exposure(meter, unit_scale)``: the auto-exposure's exposure of this frame (default:
        a still frame's, from the config's drawn history); ``motion(exposure_time_s)``: the
        end camera's pose in the exposure's start camera frame, or None (default: the
        config's drawn velocity); ``frame_index``: the frame's noise is drawn afresh from a
        generator of (``cfg.noise_seed``, ``frame_index``); ``wire_sweep(exposure_time_s)``:
        the lowest and highest the wire was over the exposure relative to its place at the
        end (m, vertical), or None (default: the config's drawn vibration)."""
        T = self.camera_pose_cv()
        if not image:
            drawing = self.renderer.render_segmentation_async(self.scene.data)
            _run_while(drawing, while_drawing)
            seg = drawing.result()
            self.last_timings = {**self.renderer.last_timings, "sky_s": 0.0, "sensor_s": 0.0,
                                 "render_wait_s": 0.0}
            return np.zeros((*seg.shape, 3), np.uint8), seg, T, {}
        rgb, seg, depth, prepared = self._render(cfg, T, while_drawing, frame_index)
        t0 = time.perf_counter()
        out, state = self._camera_image(cfg, rgb, seg, depth, T, prepared, exposure, motion,
                                        wire_sweep)
        self.last_timings["sensor_s"] = time.perf_counter() - t0
        return out, seg, T, state

    def _render(self, cfg: FrameConfig, T: np.ndarray,
                while_drawing: Callable[[], None] | None = None, frame_index: int = 0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Colour, geom ids and depth of the current state, and :meth:`_sky_and_glare` of pose
        ``T``, computed while the renderer draws (then ``while_drawing()``, if given).
        ``last_timings``: the renderer's and the sky's seconds, and ``render_wait_s``, what
        was left of the drawing after them."""
        drawing = self.renderer.render_async(self.scene.data)
        t0 = time.perf_counter()
        prepared = self._sky_and_glare(cfg, T, frame_index)
        t1 = time.perf_counter()
        _run_while(drawing, while_drawing)
        t2 = time.perf_counter()
        rgb, seg, depth = drawing.result()
        self.last_timings = {**self.renderer.last_timings, "sky_s": t1 - t0,
                             "render_wait_s": time.perf_counter() - t2}
        return rgb, seg, depth, prepared

    def _pose_scene(self, cfg: FrameConfig) -> None:
        """Apply ``cfg`` to the model and put the camera where it asks."""
        sc, m, d = self.scene, self.scene.model, self.scene.data
        self.apply_world(cfg)
        T_cv = camera_pose_for(cfg, sc.intrinsics, sc.wire_radius_m)
        T_mj = T_cv.copy()
        T_mj[:3, :3] = mujoco_to_cv(T_cv[:3, :3])  # the same flip converts both ways
        sc.set_camera_pose(T_mj, self._arm_qpos(cfg))
        # The wire where its vibration has it now (the camera was placed by its rest).
        a, phase = cfg.vibration_amplitude_mm / 1000.0, np.radians(cfg.vibration_phase_deg)
        sc.wire_offset = np.array([0.0, 0.0, a * np.sin(phase)])
        if a:
            m.body_pos[self._wire_bodies] += sc.wire_offset
        mujoco.mj_forward(m, d)

    def camera_pose_cv(self) -> np.ndarray:
        """The rendering camera's pose (4x4, world from camera, CV convention)."""
        pos, xmat = self.scene.camera_pose_mujoco()
        T = np.eye(4)
        T[:3, :3] = mujoco_to_cv(xmat)
        T[:3, 3] = pos
        return T

    def _sky_and_glare(self, cfg: FrameConfig, T: np.ndarray, frame_index: int = 0) -> dict:
        """What the camera model needs of the camera's pose ``T`` alone (computed while the
        renderer draws): the sky in linear light with the sun, the sun's image and splat,
        each pixel's angle to the sun, the haze's airlight, the frame's noise."""
        intr = self.scene.intrinsics
        to_sun = self.scene.sun_direction
        dl = frame_daylight(cfg)
        sun_angle = float(np.degrees(np.arccos(np.clip(T[:3, 2] @ to_sun, -1, 1))))
        sun_c = T[:3, :3].T @ to_sun
        sun_uv = None
        if sun_c[2] > 1e-3:
            sun_uv = (intr.cu + intr.f * sun_c[0] / sun_c[2],
                      intr.cv + intr.f * sun_c[1] / sun_c[2])
        # The sky is smooth: evaluate it on a 4x coarser grid and upsample.
        K4 = intr.K.copy()
        K4[:2] /= 4
        K4[:2, 2] = (K4[:2, 2] * 4 + 0.5) / 4 - 0.5
        rays = pixel_rays(K4, T[:3, :3], intr.width // 4, intr.height // 4)
        sky = sky_image(rays, cfg, to_sun, dl).astype(np.float32)
        sky = cv2.resize(sky, (intr.width, intr.height), interpolation=cv2.INTER_LINEAR)
        splat = sun_in_sky(sky, intr.K, sun_uv, dl)
        cos_sun = None
        if cfg.window_haze > 0 and dl.direct > 0:
            cos_sun = cv2.resize((rays @ to_sun).astype(np.float32),
                                 (intr.width // 8, intr.height // 8),
                                 interpolation=cv2.INTER_AREA)
        rng = np.random.default_rng([int(cfg.noise_seed), int(frame_index)])
        noise = cam.standard_normals(rng, (intr.height, intr.width, 3))
        shot = Shot(K=intr.K, dl=dl, sun_uv=sun_uv, sun_cos_axis=float(sun_c[2]), splat=splat,
                    airlight=airlight(to_sun, dl, cfg.visibility_m), cos_sun=cos_sun,
                    window_drops=window_drops(cfg, intr.width, intr.height),
                    sun_rgb=color_temperature_rgb(cfg.color_temp_k).astype(np.float32))
        return {"sky": sky, "shot": shot, "sun_angle": sun_angle, "noise": noise}

    def _camera_image(self, cfg: FrameConfig, rgb: np.ndarray, seg: np.ndarray,
                      depth: np.ndarray, T: np.ndarray, prepared: dict | None = None,
                      exposure: Callable[[cam.Meter, float], cam.Exposure] | None = None,
                      motion: Callable[[float], np.ndarray | None] | None = None,
                      wire_sweep: Callable[[float], tuple[float, float] | None] | None = None
                      ) -> tuple[np.ndarray, dict]:
        """The camera model on the render: (image, camera state).  ``prepared``:
        :meth:`_sky_and_glare` of ``T``, if already computed."""
        prepared = prepared or self._sky_and_glare(cfg, T)
        shot: Shot = prepared["shot"]
        background = seg < 0
        sky = prepared["sky"] if background.any() else None
        if cfg.wet:
            shot.spots = self._wire_drops(cfg, T, rgb, depth, background, shot)
        lin, ostats = optical_image(rgb, background, depth, sky, cfg, shot)
        meter = cam.Meter(lin, None, cfg.gamma)  # vignetting is in the image already
        unit = cam.exposure_scale(shot.dl.ref, cfg.f_number)
        if exposure is None:
            e = cam.still_exposure(meter, unit, cfg.ae_band, cfg.ae_step_ev, cfg.ae_frames)
        else:
            e = exposure(meter, unit)
        T_se = (motion or self._drawn_motion(cfg, T))(e.time_s)
        sweep = (wire_sweep or (lambda t: still_wire_sweep(cfg, t)))(e.time_s)
        disp, blur_px = self._displacement(shot.K, seg, depth, T_se)
        offset, sweep_px = None, 0.0
        if sweep is not None and sweep[1] > sweep[0]:
            disp, offset, sweep_px = self._wire_motion(shot.K, seg, depth, T, sweep, disp)
            if offset is not None:
                blur_px = sweep_px
        image, estats = expose(lin, cfg, e, disp, prepared["noise"], offset)
        state = {"exposure_s": e.time_s, "gain": e.gain, "ae_error_ev": cam.ae_error_ev(meter, e),
                 "yavg": meter.yavg(e.scale), "motion_blur_px": blur_px,
                 "wire_sweep_px": sweep_px,
                 "saturated_fraction": meter.saturated(e.scale), **estats, **ostats,
                 "sun_angle_to_view_deg": prepared["sun_angle"]}
        return image, state

    def _displacement(self, K: np.ndarray, seg: np.ndarray, depth: np.ndarray,
                      T_se: np.ndarray | None) -> tuple[np.ndarray | None, float]:
        """Each pixel's image motion over the exposure (None when it stays under half a
        pixel: below the lens's own blur) and the blur's length on the wire (the median over
        its visible pixels; over the scene's without it), measured on every 8th pixel: the
        robot's own pixels, rigid on the camera, do not move."""
        if T_se is None or cam.motion_bound_px(T_se, float(K[0, 0]), 0.004) < 0.05:
            return None, 0.0  # still, as seen from the near clip plane (4 mm) out
        z = np.where(seg < 0, np.float32(1e4), depth)
        sub = (slice(None, None, 8), slice(None, None, 8))
        seg_s = seg[sub]
        scene_s = ~self._robot_lut[seg_s + 1]
        if not scene_s.any():
            return None, 0.0
        small = cam.motion_displacement(_sub_K(K, 8), np.ascontiguousarray(z[sub]), T_se)
        length = np.hypot(small[..., 0], small[..., 1]) * 8.0
        wire = self._wire_lut[seg_s + 1]
        pick = wire if wire.any() else scene_s
        blur_px = float(np.median(length[pick]))
        if float(length[scene_s].max()) < 0.5:
            return None, blur_px
        if self._robot_range is not None:
            robot = (seg >= self._robot_range[0]) & (seg <= self._robot_range[1])
        else:
            robot = self._robot_lut[seg + 1]
        disp = cam.motion_displacement(K, z, T_se)
        disp[robot] = 0.0
        return disp, blur_px

    def _wire_motion(self, K: np.ndarray, seg: np.ndarray, depth: np.ndarray, T: np.ndarray,
                     sweep: tuple[float, float], disp: np.ndarray | None
                     ) -> tuple[np.ndarray | None, np.ndarray | None, float]:
        """The wire's own motion over the exposure on top of the camera's ``disp``: the wire
        was between ``sweep`` (m, vertical, relative to its place at the end) during it, so a
        pixel saw the wire whenever the wire's image, moved back by the wire's displacement
        then, covered it.  Each pixel of the wire and of the band it swept (what lies behind
        it, not the robot) gathers along that path: ``(disp, offset, sweep_px)`` for
        :func:`sim.camera.motion_blur` (path ``p + offset + s disp``) and the sweep's length on
        the wire (px, median); ``offset`` None where the sweep stays under half a pixel."""
        wire = self._wire_lut[seg + 1]
        if not wire.any():
            return disp, None, 0.0
        lo, hi = sweep
        step = 1e-3
        T_up = np.eye(4)
        T_up[:3, 3] = T[:3, :3].T @ np.array([0.0, 0.0, step])
        z = np.where(seg < 0, np.float32(1e4), depth)
        sub = (slice(None, None, 8), slice(None, None, 8))  # first on every 8th pixel: cheap
        wire_s = wire[sub]
        if wire_s.any():
            g_s = cam.motion_displacement(_sub_K(K, 8), np.ascontiguousarray(z[sub]), T_up)
            rough = float(np.median(np.hypot(*g_s[wire_s].T))) * 8.0 / step * (hi - lo)
            if rough < 0.25:  # well under the half pixel that blurs
                return disp, None, rough
        g = cam.motion_displacement(K, z, T_up) / np.float32(step)  # px per m of the wire's rise
        g_wire = g[wire]
        sweep_px = float(np.median(np.hypot(g_wire[:, 0], g_wire[:, 1]))) * (hi - lo)
        if sweep_px < 0.5:
            return disp, None, sweep_px
        g_mean = g_wire.mean(0)
        reach = int(np.ceil(max(-lo, hi) * float(np.hypot(*g_mean)))) + 1
        d = g_mean / max(float(np.hypot(*g_mean)), 1e-9)
        kernel = np.zeros((2 * reach + 1, 2 * reach + 1), np.uint8)
        ends = [(int(round(reach + k * reach * d[0])), int(round(reach + k * reach * d[1])))
                for k in (-1, 1)]
        cv2.line(kernel, ends[0], ends[1], 1)
        band = cv2.dilate(wire.astype(np.uint8), kernel) > 0
        band &= ~self._robot_lut[seg + 1]
        band &= wire | (z > 0.9 * float(np.median(z[wire])))  # not what stands before it
        gb = np.where(wire[..., None], g, g_mean.astype(np.float32))[band]
        out = np.zeros((*seg.shape, 2), np.float32) if disp is None else disp
        offset = np.zeros((*seg.shape, 2), np.float32)
        offset[band] = -hi * gb
        out[band] = (hi - lo) * gb
        return out, offset, sweep_px

    def _drawn_motion(self, cfg: FrameConfig, T: np.ndarray
                      ) -> Callable[[float], np.ndarray | None]:
        """A still frame's motion: the config's camera velocity (CV camera frame: m/s, then
        rad/s) and, on a hanging robot, the chassis's roll about the wire (which carries the
        camera around the wire's axis), held over the exposure; the end camera's pose in the
        start camera's frame.  ``T``: the camera's pose (world from CV camera)."""
        v = np.asarray(cfg.cam_velocity[:3], dtype=float)
        w = np.asarray(cfg.cam_velocity[3:6], dtype=float)
        rate = np.radians(cfg.chassis_roll_rate_degps)
        if rate:
            point, axis = self.scene.wire_axis_world()
            R = T[:3, :3]
            w = w + R.T @ (rate * axis)  # the camera turns with the chassis about the wire
            v = v + R.T @ np.cross(rate * axis, T[:3, 3] - point)

        def motion(t: float) -> np.ndarray | None:
            if not (np.any(v) or np.any(w)):
                return None
            T = np.eye(4)
            T[:3, :3] = cam.rotation_from_vector(w * t)
            T[:3, 3] = v * t
            return T
        return motion

    def _wire_drops(self, cfg: FrameConfig, T: np.ndarray, rgb: np.ndarray, depth: np.ndarray,
                    background: np.ndarray, shot: Shot) -> list:
        """The drops hanging under a wet wire as the camera sees them: (u, v, radius px,
        linear rgb) each.  A water film under a cylinder breaks into drops about 24 mm apart
        (Rayleigh-Taylor, ``sim.config.DROP_SPACING_MM``); a drop, a small ball lens, shows the
        sky and the wire behind it, inverted: half of each, as seen through two water-air
        surfaces (93 %)."""
        intr = self.scene.intrinsics
        rng = np.random.default_rng(cfg.drop_seed)
        spacing = cfg.drop_spacing_mm / 1000.0
        x = cfg.look_x_m - 0.6 + spacing * (np.arange(int(1.2 / spacing)) + rng.uniform())
        x = x + rng.uniform(-0.2, 0.2, size=len(x)) * spacing
        x = x[rng.uniform(size=len(x)) < 0.8]  # not every site holds a drop at a time
        r_d = cfg.drop_radius_mm / 1000.0 * rng.uniform(0.7, 1.2, size=len(x))
        z = WIRE_HEIGHT_M + self.scene.wire_offset[2] - self.scene.wire_radius_m - 0.8 * r_d
        pts = np.stack([x, np.zeros_like(x), z], axis=1)
        pc = (pts - T[:3, 3]) @ T[:3, :3]  # in the camera frame
        out = []
        sky_lin = shot.dl.sky / shot.dl.ref  # the sky's mean radiance, E / pi in E_ref / pi
        h, w = depth.shape
        for p, r in zip(pc, r_d, strict=True):
            if p[2] < 0.02:
                continue
            u = intr.cu + intr.f * p[0] / p[2]
            v = intr.cv + intr.f * p[1] / p[2]
            iu, iv = int(round(u)), int(round(v))
            if not (0 <= iu < w and 0 <= iv < h):
                continue
            if not background[iv, iu] and depth[iv, iu] < p[2] - r:
                continue  # something nearer hides it
            behind = to_linear(rgb[iv:iv + 1, iu:iu + 1])[0, 0]
            colour = 0.93 * (0.5 * sky_lin * np.ones(3) + 0.5 * behind)
            out.append((float(u), float(v), float(intr.f * r / p[2]), colour))
        return out

    def make_image(self, cfg: FrameConfig) -> np.ndarray:
        """Only the camera's image of ``cfg`` (no labels, no mask): the bare render loop."""
        self._pose_scene(cfg)
        T = self.camera_pose_cv()
        rgb, seg, depth, prepared = self._render(cfg, T)
        return self._camera_image(cfg, rgb, seg, depth, T, prepared)[0]

    def make(self, cfg: FrameConfig) -> Frame:
        """The camera image of ``cfg`` with its mask, labels and the camera's state."""
        sc = self.scene
        t0 = time.perf_counter()
        self._pose_scene(cfg)
        t1 = time.perf_counter()
        T = self.camera_pose_cv()
        rgb, seg, depth, prepared = self._render(cfg, T)
        t2 = time.perf_counter()
        image, state = self._camera_image(cfg, rgb, seg, depth, T, prepared)
        t3 = time.perf_counter()
        sun_angle = prepared["sun_angle"]
        point, direction = sc.wire_axis_world()
        lab = wire_line_label(T, point, direction, sc.wire_radius_m, sc.intrinsics)
        mask = np.isin(seg, sc.wire_geom_ids)
        visible = int(mask.sum())
        wire = oracle_label(lab, visible)
        central, fan = sc.rangefinder_readings()
        defocus_px = float(cam.coc_px(lab.depth_m, cfg.focus_m, sc.intrinsics.f, cfg.f_number))
        labels = {
            "has_wire": wire["has_wire"],
            "theta_deg": round(wire["theta_deg"], 4),
            "lambda_px": round(wire["lambda_px"], 4),
            "wire_width_px": round(wire["width_px"], 3),
            "depth_m": round(lab.depth_m, 5),
            "visible_wire_px": visible,
            "light_bucket": light_bucket(cfg, sun_angle),
            "clutter": clutter_bucket(cfg),
            "tower_dist_m": round(abs(cfg.tower_offset_m), 3),
            "tower_members": sc.tower_members * sc.towers_drawn,
            "tree_count": len(cfg.trees),
            "gw_height_m": round(sc.ground_depth_m, 3),
            "gw_slope_deg": round(float(np.degrees(sc.line_tilt_rad)), 4),
            "sun_angle_to_view_deg": round(sun_angle, 3),
            # The wire's vibration now (a hanging robot's frame; 0 when still): its rise at the
            # look point and its upward speed.
            "wire_offset_mm": round(1000.0 * float(sc.wire_offset[2]), 4),
            "wire_speed_mps": round(wire_speed_mps(cfg), 5),
            # The gripper's rangefinders (-1: no hit), for the non-vision baseline.
            "range_m": round(central, 5),
            "range_fan_m": ";".join(f"{r:.5f}" for r in fan),
            # The camera's state (sim.camera) and the breakdowns' classes.
            **self.camera_labels(state, defocus_px),
            "wire_sun_shadowed": round(self.wire_shadowed(cfg, T), 3),
            "weather": weather_bucket(cfg),
        }
        t4 = time.perf_counter()
        return Frame(
            image=image,
            mask=(mask * 255).astype(np.uint8),
            labels=labels,
            timings={"scene_s": t1 - t0, "render_s": t2 - t1, "sky_sensor_s": t3 - t2,
                     "labels_s": t4 - t3},
        )

    @staticmethod
    def camera_labels(state: dict, defocus_px: float) -> dict:
        """The camera state's columns of labels.csv (and of the env's ``info["camera"]``)."""
        return {
            "exposure_s": float(f"{state['exposure_s']:.6g}"),
            "gain": round(state["gain"], 4),
            "ae_error_ev": round(state["ae_error_ev"], 4),
            "yavg": round(state["yavg"], 2),
            "motion_blur_px": round(state["motion_blur_px"], 3),
            "wire_sweep_px": round(state.get("wire_sweep_px", 0.0), 3),
            "defocus_px": round(defocus_px, 3),
            "coc_sky_px": round(state["coc_sky_px"], 3),
            "saturated_fraction": round(state["saturated_fraction"], 5),
            "sun_flux_px": float(f"{state['sun_flux_px']:.5g}"),
            **camera_buckets(state["motion_blur_px"], defocus_px, state["ae_error_ev"]),
        }

    def wire_shadowed(self, cfg: FrameConfig, T: np.ndarray, n: int = 9) -> float:
        """The share of the wire in view that lies in the shadow of something between it and
        the sun (a ray from the wire's sunward surface to the sun, MuJoCo's ``mj_ray``, over
        what the camera shows), recorded.  -1 with no direct sun."""
        sc = self.scene
        to_sun = sc.sun_direction
        if cfg.direct_klx <= 0 or to_sun[2] <= 0:
            return -1.0
        point, direction = sc.wire_axis_world()
        intr = sc.intrinsics
        xs = cfg.look_x_m + np.linspace(-0.5, 0.5, 41)
        pts = point + (xs - point[0])[:, None] * direction
        pc = (pts - T[:3, 3]) @ T[:3, :3]
        ok = pc[:, 2] > 0.02
        u = intr.cu + intr.f * pc[:, 0] / np.where(ok, pc[:, 2], 1)
        v = intr.cv + intr.f * pc[:, 1] / np.where(ok, pc[:, 2], 1)
        ok &= (u >= 0) & (u < intr.width) & (v >= 0) & (v < intr.height)
        if not ok.any():
            return -1.0
        idx = np.flatnonzero(ok)
        idx = idx[np.linspace(0, len(idx) - 1, min(n, len(idx))).round().astype(int)]
        dist = self._sun_rays(xs[idx])
        return float(np.mean(dist >= 0))

    def _sun_rays(self, xs: np.ndarray) -> np.ndarray:
        """Distances (m, -1: none) from the wire's sunward surface at ``xs`` along the axis
        to whatever blocks the sun (``mj_ray`` over the geoms the render shows)."""
        sc = self.scene
        m, d = sc.model, sc.data
        to_sun = sc.sun_direction
        point, direction = sc.wire_axis_world()
        perp = to_sun - (to_sun @ direction) * direction
        perp /= max(np.linalg.norm(perp), 1e-9)
        pts = point + (xs - point[0])[:, None] * direction + (sc.wire_radius_m + 0.003) * perp
        group = np.array([1, 1, 1, 0, 0, 0], np.uint8)  # what the render shows
        geomid = np.zeros(1, np.int32)
        out = np.full(len(xs), -1.0)
        for k, p in enumerate(pts):
            out[k] = mujoco.mj_ray(m, d, p, to_sun, group, 1, -1, geomid)
        return out

    def close(self) -> None:
        self.renderer.close()
