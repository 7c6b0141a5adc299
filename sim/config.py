"""Every randomised parameter of a frame, drawn from one ``numpy.random.Generator``.

A :class:`FrameConfig` holds all that makes one frame what it is: light, sky, the wire's surface,
obstacles, distractors, the robot's posture, the camera's pose relative to the wire, and the
sensor model.  Nothing random happens outside :func:`sample_frame`; the scene only applies a
config.  :func:`frame_rng` gives frame i of a set its own generator, from (seed, set, i) alone, so
any number of workers and any resume give the same frames.

Ranges (issue 2, docs/CONVENTIONS.md §2):
- sun elevation 5 to 90 degrees, any azimuth, and at dusk (one frame in ten) 6 degrees below to
  5 above the horizon; in about one frame in five the sun is placed 3 to 35 degrees from the
  camera's optical axis (backlight and glare into the lens);
- cloud cover from clear (harsh sun) to overcast, clouds of optical depth 1 to 60 whose cover in
  the sun's direction decides whether the wire lies in a cloud's shadow; haze (visibility 5 to
  50 km) and, in one frame in twelve, fog (100 m to 1 km); in one frame in seven the wire is
  wet after rain (darker, glossier, drops hanging under it, drops on the camera's window);
  colour temperature 2800 to 7500 K (warmer for a low sun); the light's levels (sun, sky, the
  ground's reflection) from the daylight model of :mod:`sim.light`;
- set A: dark, matte, weathered wire with stains, rust and occasionally a broken strand; set B:
  bright, specular, clean aluminium;
- camera: the wire 12 to 30 px wide, |θ| up to 60 degrees, λ across the frame, and a share of
  frames (5 to 20 per cent, 12 by default) with the wire out of view;
- an obstacle (Stockbridge damper or suspension clamp) near the grasp span in a third of frames;
- the line around the wire (:mod:`sim.line`): a tower family, its span and sag, the nearest
  tower where the obstacle puts it (a clamp hangs from the tower's earth-wire peak; the first
  damper is a metre or so from the clamp; elsewhere anywhere along the span), the phases'
  insulators and conductors, the steel's weathering, trees beside the line's corridor, the
  air's visibility, the robot's body beyond the obstacle it is crossing;
- camera (:mod:`sim.camera`): the lens's focus distance (0.12 to 0.30 m), its veiling glare
  and surface reflectances (ghosts), a dirty window, the JPEG quality (60 to 95), the camera's
  motion during the exposure (drawn from the closed loop's measured speeds), the
  auto-exposure's state (a camera that has just moved: the brightness step it met and the
  frames since), gamma, shot and read noise drawn afresh for every frame, slight blur.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from conventions import IMAGE_HEIGHT, IMAGE_WIDTH

from .light import cloud_cover_at, daylight, render_lights
from .line import (
    CATENARY_M,
    FAMILIES,
    FAMILY_NAMES,
    GW_TIGHTER,
    damper_clamp_distance_m,
    string_length_m,
)
from .trees import SPECIES, SPECIES_HEIGHT_M

__all__ = [
    "SETS",
    "MOTIONS",
    "GenerationOptions",
    "FrameConfig",
    "frame_rng",
    "sample_frame",
    "light_bucket",
    "clutter_bucket",
    "relocate_obstacle",
    "weather_bucket",
    "frame_daylight",
    "LOOP_SPEED_QUANTILES",
    "camera_axis",
]

SETS = ("A", "B")
MOTIONS = ("still", "hanging")  # GenerationOptions.motion
ARM_DQ_MAX = 0.35  # the arm's posture: each joint within ±this (x its half range, at most 1 rad)
N_TOWER = 3  # the towers of the line within reach: the nearest, and one span either side
N_TREE = 6
# The robot on the wire (sim.scene's chassis): its wheels 0.15 m either side of the chassis,
# the other arm's head 0.4 m beyond it; the obstacles' half lengths along the wire (the
# damper's weights end 0.34 m from its clamp; the suspension clamp's saddle is 0.16 m long).
WHEEL_X_M = 0.15
OBSTACLE_HALF_M = {"damper": 0.34, "clamp": 0.08}
# Bare wire the gripper needs either side of the grasp point beyond a fitting: its rollers
# sit 0.06 m either side of the groove with 26 mm flanges (assets/robot/README.md), and a margin.
CLEAR_M = 0.15
TOWER_NEAR_M = 5.0  # clutter: a tower's members within a few metres
TOWER_FAR_M = 100.0  # clutter: a tower still more than a speck

# The camera's speeds in the closed loop (measured: 24 oracle episodes, env seeds 100 to 123,
# 3442 control steps; the camera's pose change per 50 ms step): quantiles (probability,
# linear m/s, angular rad/s).  Still frames draw the camera's motion during their exposure
# from these.
LOOP_SPEED_QUANTILES = (
    (0.00, 0.0, 0.0),
    (0.05, 0.0012, 0.0004),
    (0.25, 0.0055, 0.0010),
    (0.50, 0.0158, 0.0022),
    (0.75, 0.0419, 0.0316),
    (0.95, 0.1120, 0.2819),
    (0.99, 0.1577, 0.5171),
    (1.00, 0.1913, 0.6201),
)
# The spread (standard deviation, stops) of the brightness step a still frame's auto-exposure
# met when the camera moved: that between two views of this world.  Measured: the exposure the
# auto-exposure settles at (relative to the frame's light, E_ref) over 200 still frames (seed
# 77, 100 of each set) spreads by 1.26 stops; the difference of two views by sqrt(2) times that.
AE_STEP_SD_EV = 1.78
# Rayleigh-Taylor: a water film hanging under the wire breaks into drops 2 pi sqrt(2) times the
# capillary length apart (2.71 mm for water at 20 C: 72.8 mN/m, 998 kg/m3): 24.1 mm.
DROP_SPACING_MM = 2 * np.pi * np.sqrt(2) * np.sqrt(72.8e-3 / (998.0 * 9.81)) * 1000


@dataclass(frozen=True)
class GenerationOptions:
    """Knobs of a data set that are not drawn per frame (they go into the manifest)."""

    width: int = IMAGE_WIDTH
    height: int = IMAGE_HEIGHT
    no_wire_fraction: float = 0.12
    obstacle_fraction: float = 0.33
    backlight_fraction: float = 0.2
    # shares of frames (coverage of the conditions, not their frequency in the field)
    dusk_fraction: float = 0.1
    fog_fraction: float = 0.08
    wet_fraction: float = 0.15
    width_px_range: tuple[float, float] = (12.0, 30.0)
    theta_max_deg: float = 60.0
    lambda_max_px: float = 150.0
    #: "still": the robot's base fixed, the wire at rest (sets A and B as the paper has them);
    #: "hanging": each frame an instant of the hanging robot, the wind drawn, the wire at a
    #: phase of its aeolian vibration and the chassis at a phase of its swing, both moving
    #: during the exposure (sim.hanging.draw_still_motion)
    motion: str = "still"

    def __post_init__(self) -> None:
        if self.motion not in MOTIONS:
            raise ValueError(f"motion must be one of {', '.join(MOTIONS)}, not {self.motion!r}")
        if not 0.05 <= self.no_wire_fraction <= 0.2:
            raise ValueError("no_wire_fraction must be within 0.05 and 0.2 (issue 2)")
        if self.width < 64 or self.height < 48:
            raise ValueError("image must be at least 64 x 48")

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class FrameConfig:
    set: str
    # Light and sky.
    sun_elevation_deg: float
    sun_azimuth_deg: float
    backlight: bool
    cloud_cover: float
    sun_intensity: float
    color_temp_k: float
    sky_brightness: float
    ambient: float
    cloud_seed: int
    # Wire surface.
    wire_variant: int
    wire_gray: float
    wire_tint: float
    wire_specular: float
    wire_shininess: float
    wire_reflectance: float
    stain_density: float
    rust_amount: float
    texture_seed: int
    broken_strand: bool
    broken_strand_x_m: float
    # Camera relative to the wire.
    has_wire_intended: bool
    view_psi_deg: float
    tilt_deg: float
    target_theta_deg: float
    target_lambda_px: float
    target_width_px: float
    look_x_m: float
    away_yaw_deg: float
    # Obstacles, distractors, robot.
    obstacle: str
    obstacle_x_m: float
    chassis_x_m: float
    arm_dq: list[float] = field(default_factory=list)
    # The line (sim.line): the tower family, span, the nearest tower's place along the wire
    # from the look point (a clamp hangs under its earth-wire peak), sag (H / w), the earth
    # wire of the family that is ours, the first damper's distance from the clamp.
    tower_family: str = "drum220"
    line_span_m: float = 400.0
    tower_offset_m: float = 200.0
    earthwire_index: int = 0
    gw_catenary_m: float = 1500.0
    phase_catenary_m: float = 1400.0
    damper_clamp_m: float = 1.0
    # Phases: insulator type and colour (porcelain brown, porcelain white, glass; silicone
    # grey or red-brown for composites), sub-conductors, conductor diameter, spacer subspan.
    insulator: str = "disc"
    insulator_colour: int = 0
    bundle: int = 1
    conductor_diameter_mm: float = 23.9
    spacer_subspan_m: float = 60.0
    steel_gray: float = 0.5
    conductor_gray: float = 0.6
    # Trees beside the corridor: [x, y, height, species index, yaw] each (line frame, m, deg).
    trees: list[list[float]] = field(default_factory=list)
    # The robot's body swinging about the wire on its wheels (wind, the arm's motion).
    chassis_roll_deg: float = 0.0
    ground_gray: float = 0.3
    # Daylight (sim.light): the drawn state of the sky and the light it gives (klx).
    backlight_offset_deg: float = 0.0  # the sun's angle from the optical axis when backlit
    turbidity: float = 1.0  # clear-sky extinction / the IES clear sky's
    cloud_tau: float = 10.0  # the clouds' optical depth
    sun_cover: float = 0.0  # the cloud cover in the sun's direction
    sun_transmittance: float = 1.0  # of the direct beam through the clouds and any fog
    csr: float = 0.05  # circumsolar ratio
    visibility_m: float = 20000.0  # meteorological optical range
    fog_depth_m: float = 0.0
    direct_klx: float = 0.0  # direct normal illuminance at the wire
    sky_klx: float = 0.0  # diffuse horizontal illuminance
    ground_klx: float = 0.0  # the ground's reflection onto a surface facing down
    ref_klx: float = 1.0  # E_ref: the render's unit (lin 1 = a white diffuser under it)
    wet: bool = False
    drop_spacing_mm: float = 0.0
    drop_radius_mm: float = 0.0
    drop_seed: int = 0
    # Sensor model (sim.camera).
    focus_m: float = 0.2
    f_number: float = 2.0
    glare_fraction: float = 0.0
    lens_reflectance: float = 0.0
    flare_seed: int = 0
    window_haze: float = 0.0
    window_seed: int = 0
    window_drops: int = 0
    jpeg_quality: int = 95
    cam_velocity: list[float] = field(default_factory=lambda: [0.0] * 6)  # m/s, rad/s (CV)
    ae_band: float = 0.0  # where in the AEC's stable region it last settled (-1 to 1)
    ae_step_ev: float = 0.0  # the brightness step the camera met when it moved
    ae_frames: int = 0  # sensor frames since
    gamma: float = 1.0
    shot_noise: float = 0.0
    read_noise: float = 0.0
    blur_sigma_px: float = 0.0
    vignetting: float = 0.0
    noise_seed: int = 0
    # The hanging robot at the frame's instant (GenerationOptions.motion "hanging"; zero for a
    # still frame): the mean wind at the robot and where it blows to (from the wire's axis),
    # the wire's aeolian vibration at the look point (vertical: amplitude A, frequency f and
    # the phase phi of A sin(phi) now) and the chassis's roll rate about the wire.
    wind_mps: float = 0.0
    wind_direction_deg: float = 0.0
    vibration_hz: float = 0.0
    vibration_amplitude_mm: float = 0.0
    vibration_phase_deg: float = 0.0
    chassis_roll_rate_degps: float = 0.0

    def row(self) -> dict:
        """Flat columns for labels.csv (lists become ``;``-joined numbers)."""
        out = {}
        for k, v in asdict(self).items():
            if isinstance(v, list):
                flat = np.asarray(v, dtype=float).ravel()
                out[k] = ";".join(f"{x:.5g}" for x in flat)
            elif isinstance(v, bool):
                out[k] = int(v)
            elif isinstance(v, float):
                out[k] = f"{v:.6g}"
            else:
                out[k] = v
        return out


def frame_rng(seed: int, set_name: str, index: int) -> np.random.Generator:
    """The generator of frame ``index`` of set ``set_name`` with ``seed``: nothing else feeds it."""
    return np.random.default_rng([int(seed), SETS.index(set_name), int(index)])


def _color_temperature(elev: float, cloud: float, jitter: float) -> float:
    clear = 2800.0 + 3000.0 * min(1.0, max(elev, 0.0) / 35.0)
    return float(np.clip(clear * (1 - cloud) + 7000.0 * cloud + jitter, 2800, 7500))


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues)."""
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def camera_axis(view_psi_deg: float, tilt_deg: float) -> np.ndarray:
    """The still-frame camera's optical axis towards the wire (``sim.frames.camera_pose_for``
    before its roll about the axis and any pan away from the wire)."""
    psi, t = np.radians(view_psi_deg), np.radians(tilt_deg)
    z = np.array([0.0, np.sin(psi), np.cos(psi)])
    y = np.array([-1.0, 0.0, 0.0])
    return -np.sin(t) * y + np.cos(t) * z


def _loop_speed(u: float, column: int) -> float:
    q = np.array(LOOP_SPEED_QUANTILES)
    return float(np.interp(u, q[:, 0], q[:, column]))


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def sample_frame(
    rng: np.random.Generator,
    set_name: str,
    opts: GenerationOptions,
    n_wire_variants: int,
    n_arm_joints: int,
) -> FrameConfig:
    """Draw every randomised parameter of one frame of set ``set_name``."""
    if set_name not in SETS:
        raise ValueError(f"unknown set {set_name!r}; choose one of {', '.join(SETS)}")
    u = rng.uniform
    has_wire = bool(u() >= opts.no_wire_fraction)
    backlight = bool(u() < opts.backlight_fraction)
    cloud = float(u() ** 1.3)
    elev = float(u(5.0, 90.0))  # a dusk frame's elevation is drawn below
    if set_name == "A":
        surface = dict(
            wire_gray=u(0.10, 0.34),
            wire_tint=u(0.0, 1.0),
            wire_specular=u(0.05, 0.3),
            wire_shininess=u(0.05, 0.3),
            wire_reflectance=0.0,
            stain_density=u(0.25, 0.9),
            rust_amount=u(0.0, 0.7),
            broken_strand=bool(u() < 0.12),
        )
    else:
        surface = dict(
            wire_gray=u(0.62, 0.9),
            wire_tint=u(0.0, 0.2),
            wire_specular=u(0.5, 1.0),
            wire_shininess=u(0.45, 0.95),
            wire_reflectance=u(0.0, 0.15),
            stain_density=u(0.0, 0.08),
            rust_amount=0.0,
            broken_strand=False,
        )
    obstacle = "none"
    if u() < opts.obstacle_fraction:
        obstacle = "damper" if u() < 0.6 else "clamp"
    side = 1.0 if u() < 0.5 else -1.0
    _retired_distractor_draws(rng)
    lo, hi = opts.width_px_range
    # The draws in the order they have always been made (so a seed gives the same scene,
    # camera and wire as before); some now feed the daylight model instead of the levels.
    azimuth = float(u(0.0, 360.0))
    turbidity = float(u(0.7, 1.25))  # once the sun's level, now the air's turbidity
    ct_jitter = float(rng.normal(0, 300))
    u(0.55, 1.25)  # once the sky's brightness: the daylight model sets it
    u(0.0, 0.12)  # once the ambient level: likewise
    cloud_seed = int(rng.integers(2**31))
    geometry = dict(
        wire_variant=int(rng.integers(n_wire_variants)),
        texture_seed=int(rng.integers(2**31)),
        broken_strand_x_m=float(u(-0.25, 0.25)),
        has_wire_intended=has_wire,
        view_psi_deg=float(u(-65.0, 65.0)),
        tilt_deg=float(u(-25.0, 25.0)),
        target_theta_deg=float(u(-opts.theta_max_deg, opts.theta_max_deg)),
        target_lambda_px=float(u(-opts.lambda_max_px, opts.lambda_max_px)),
        target_width_px=float(np.exp(u(np.log(lo), np.log(hi)))),
        look_x_m=float(u(-0.3, 0.3)),
        away_yaw_deg=float(side * u(45.0, 80.0)) if not has_wire else 0.0,
        obstacle=obstacle,
        obstacle_x_m=float(u(0.06, 0.3) * (1 if u() < 0.5 else -1)),
        chassis_x_m=float(u(0.5, 1.2) * (1 if u() < 0.5 else -1)),
        ground_gray=float(u(0.15, 0.45)),
    )
    sensor = dict(
        ae_band=float(u(-1.0, 1.0)),  # once the exposure error of +-1 stop
        gamma=float(u(0.85, 1.2)),
        shot_noise=float(u(1e-4, 1e-3)),
        read_noise=float(u(0.5, 3.0)),
        blur_sigma_px=float(u(0.0, 1.0)),
        vignetting=float(u(0.0, 0.35)),
        noise_seed=int(rng.integers(2**31)),
    )
    # --- the draws added with the daylight and camera models, after all the others ---
    dusk = bool(u() < opts.dusk_fraction)
    dusk_elev = float(u(-6.0, 5.0))  # civil twilight to a sun 5 degrees up
    fog = bool(u() < opts.fog_fraction)
    fog_vis = float(np.exp(u(np.log(100.0), np.log(1000.0))))  # fog: under 1 km (WMO)
    haze_vis = float(np.exp(u(np.log(5000.0), np.log(50000.0))))  # haze to clear air
    fog_depth = float(u(50.0, 300.0))  # radiation fog's depth (Gultepe et al. 2007)
    wet = bool(u() < opts.wet_fraction)
    cloud_tau = float(np.exp(u(np.log(1.0), np.log(60.0))))  # ISCCP thin to thick
    csr = float(np.exp(u(np.log(0.005), np.log(0.3))))  # Buie et al.'s measured range
    back_off = float(u(3.0, 35.0))
    back_turn = float(u(0.0, 2 * np.pi))
    optics = dict(
        focus_m=float(u(0.12, 0.30)),  # focused by hand somewhere in the grasp range
        f_number=2.0,
        glare_fraction=float(u(0.01, 0.04)),
        lens_reflectance=float(np.exp(u(np.log(0.005), np.log(0.04)))),
        flare_seed=int(rng.integers(2**31)),
        window_haze=float(np.exp(u(np.log(0.002), np.log(0.2)))),
        window_seed=int(rng.integers(2**31)),
        jpeg_quality=int(rng.integers(60, 96)),
    )
    n_drops = int(rng.poisson(8.0))
    speed = _loop_speed(float(u()), 1)
    rate = _loop_speed(float(u()), 2)
    v_dir, w_dir = _unit(rng), _unit(rng)
    ae_step = float(rng.normal(0.0, AE_STEP_SD_EV))
    ae_frames = int(rng.integers(0, 21))
    drop = dict(drop_spacing_mm=float(DROP_SPACING_MM * u(0.8, 1.25)),
                drop_radius_mm=float(u(1.0, 2.5)), drop_seed=int(rng.integers(2**31)))

    # --- the sun's place ---
    if dusk:
        elev = dusk_elev
    if backlight:  # the sun near the optical axis (towards the wire)
        axis = camera_axis(geometry["view_psi_deg"], geometry["tilt_deg"])
        side_v = np.cross(axis, [0.0, 0.0, 1.0])
        if np.linalg.norm(side_v) < 1e-6:
            side_v = np.array([1.0, 0.0, 0.0])
        off = _rot(side_v, np.radians(back_off)) @ axis
        to_sun = _rot(axis, back_turn) @ off
        azimuth = float(np.degrees(np.arctan2(to_sun[1], to_sun[0])) % 360.0)
        if not dusk:
            elev = float(np.clip(np.degrees(np.arcsin(np.clip(to_sun[2], -1, 1))), 5.0, 90.0))
    el, az = np.radians(elev), np.radians(azimuth)
    to_sun = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    visibility = fog_vis if fog else haze_vis
    # --- the daylight (sim.light) and the render's light levels from it ---
    sun_cover = cloud_cover_at(to_sun, cloud_seed, cloud) if elev > 0 else 1.0
    rho_ground = geometry["ground_gray"] ** 2.2  # the rendered ground's linear albedo
    dl = daylight(elev, cloud, cloud_tau, sun_cover, turbidity, visibility,
                  fog_depth if fog else 0.0, rho_ground, csr)
    sun_level, fill_level, ambient_level = render_lights(dl)
    sky_brightness = fill_level / 0.15  # scene.py's fill light is 0.15 x the sky's brightness
    if wet:
        # a water film: a sharp, strong highlight (MuJoCo's Phong terms have no unit: the
        # glossiest of set B's); the darkening of the wire is in its texture (sim.frames)
        surface["wire_specular"] = max(surface["wire_specular"], 0.8)
        surface["wire_shininess"] = max(surface["wire_shininess"], 0.9)
    cfg = FrameConfig(
        set=set_name,
        sun_elevation_deg=float(elev),
        sun_azimuth_deg=azimuth,
        backlight=backlight,
        cloud_cover=cloud,
        sun_intensity=sun_level,
        color_temp_k=_color_temperature(elev, cloud, ct_jitter),
        sky_brightness=float(sky_brightness),
        ambient=float(ambient_level / max(sky_brightness, 1e-6)),
        cloud_seed=cloud_seed,
        **geometry,
        backlight_offset_deg=back_off if backlight else 0.0,
        turbidity=turbidity,
        cloud_tau=cloud_tau,
        sun_cover=float(sun_cover),
        sun_transmittance=dl.sun_transmittance,
        csr=csr,
        visibility_m=visibility,
        fog_depth_m=fog_depth if fog else 0.0,
        direct_klx=dl.direct,
        sky_klx=dl.sky,
        ground_klx=dl.ground,
        ref_klx=dl.ref,
        wet=wet,
        **(drop if wet else {}),
        **optics,
        window_drops=n_drops if wet else 0,
        cam_velocity=[float(x) for x in np.concatenate([speed * v_dir, rate * w_dir])],
        ae_step_ev=ae_step,
        ae_frames=ae_frames,
        **sensor,
        **{k: (float(v) if not isinstance(v, bool) else v) for k, v in surface.items()},
    )
    _sample_line(rng, cfg)  # last, so that the world's draws never shift the others
    # The arm's posture, after the world (world 0 drew it among the geometry, but its joints
    # were never found, so it drew nothing and every still frame showed the home posture).
    cfg.arm_dq = [float(x) for x in u(-ARM_DQ_MAX, ARM_DQ_MAX, size=n_arm_joints)]
    return cfg


def _retired_distractor_draws(rng: np.random.Generator) -> None:
    """The draws the retired distractors took here (0 to 3 towers of six members beside
    the wire, 0 to 2 conductors beside it, 0 to 4 trees as ellipsoids), in their order and
    number: every parameter drawn after them (light, wire, camera, sensor) keeps its value
    in frame i of a set across the change of the world, so that the world's effect on a set
    is measured frame by frame.  The world itself is drawn last (:func:`_sample_line`)."""
    u = rng.uniform
    for n, k in ((3, 5), (2, 4), (4, 4)):
        for _ in range(int(rng.integers(0, n + 1))):
            for _ in range(k + 1):  # k numbers and one sign
                u()


def _damper_clamp(rng: np.random.Generator, gw_catenary_m: float) -> float:
    """The first damper's distance from the clamp (sim.line.damper_clamp_distance_m): the
    top of the aeolian wind range 4 to 7 m/s, the placement fraction 0.9 to 0.95."""
    return damper_clamp_distance_m(gw_catenary_m, float(rng.uniform(4.0, 7.0)),
                                   float(rng.uniform(0.9, 0.95)))


def _place_robot(rng: np.random.Generator, cfg: FrameConfig) -> None:
    """The robot's chassis beyond the obstacle it is crossing: the off-line arm reaches over
    the obstacle to the grasp point, the chassis hangs from the other arm on the near side
    of it, its nearer wheel clear of the obstacle."""
    if cfg.obstacle == "none":
        return
    s = math.copysign(1.0, cfg.obstacle_x_m)
    near = abs(cfg.obstacle_x_m) + OBSTACLE_HALF_M[cfg.obstacle] + WHEEL_X_M + 0.05
    cfg.chassis_x_m = float(s * rng.uniform(max(0.5, near), max(0.5, near) + 0.7))


def _clear_of_near_damper(cfg: FrameConfig) -> bool:
    """With a clamp as the obstacle: is the damper on the grasp point's side of the clamp
    clear of the gripper?"""
    if cfg.obstacle != "clamp":
        return True
    x = cfg.tower_offset_m - math.copysign(cfg.damper_clamp_m, cfg.tower_offset_m)
    return abs(x) - OBSTACLE_HALF_M["damper"] >= CLEAR_M


def _draw_tensions(rng: np.random.Generator, cfg: FrameConfig) -> None:
    """The phases' and the earth wire's H / w: the phases' at least what keeps the lowest
    conductor its clearance above the ground at mid-span (sag = L^2 / (8 H/w)), the earth
    wire a little tighter."""
    fam = FAMILIES[cfg.tower_family]
    lowest = min(z for _, z in fam.phases) - string_length_m(fam, cfg.insulator)
    least = cfg.line_span_m**2 / (8.0 * (lowest - fam.ground_clearance_m))
    c_lo = max(CATENARY_M[0], least)
    cfg.phase_catenary_m = float(rng.uniform(c_lo, max(CATENARY_M[1], c_lo * 1.1)))
    cfg.gw_catenary_m = float(cfg.phase_catenary_m * rng.uniform(*GW_TIGHTER))


def _clear_near_damper(rng: np.random.Generator, cfg: FrameConfig) -> None:
    """With a clamp as the obstacle, the damper on the grasp point's side of it clear of
    the gripper: the damper's distance (and, where no wind range gives one, the line's
    tensions) drawn again from the same rules until it is (a draw conditioned on the robot
    grasping bare wire)."""
    for k in range(1000):
        if _clear_of_near_damper(cfg):
            return
        if k % 10 == 9:
            _draw_tensions(rng, cfg)
        cfg.damper_clamp_m = _damper_clamp(rng, cfg.gw_catenary_m)
    raise RuntimeError(f"no damper placement leaves the wire {cfg.obstacle_x_m:+.2f} m from "
                       "the clamp bare; put the grasp point nearer to or farther from it")


def _sample_line(rng: np.random.Generator, cfg: FrameConfig) -> None:
    """The line around the wire: family, span, sag, the nearest tower, insulators,
    conductors, weathering, visibility, trees; the robot beyond the obstacle."""
    u = rng.uniform
    fam = FAMILIES[FAMILY_NAMES[int(rng.integers(len(FAMILY_NAMES)))]]
    span = float(u(*fam.spans_m))
    insulator = "disc" if u() < 0.5 else "composite"
    cfg.tower_family, cfg.line_span_m, cfg.insulator = fam.name, span, insulator
    _draw_tensions(rng, cfg)  # the sag
    cfg.insulator_colour = int(rng.integers(3 if insulator == "disc" else 2))
    cfg.bundle = int(fam.bundles[int(rng.integers(len(fam.bundles)))])
    cfg.conductor_diameter_mm = float(
        fam.conductors_mm[int(rng.integers(len(fam.conductors_mm)))])
    # Spacers of bundles every 50 to 70 m (subspans of bundled lines, EPRI "Transmission Line
    # Reference Book: Wind-Induced Conductor Motion", 2nd ed. 2006).
    cfg.spacer_subspan_m = float(u(50.0, 70.0))
    cfg.earthwire_index = int(rng.integers(len(fam.earthwires)))
    cfg.damper_clamp_m = _damper_clamp(rng, cfg.gw_catenary_m)
    # The nearest tower: at a clamp, the clamp's own; beyond a damper, one damper distance
    # on; elsewhere anywhere along the span (its distance uniform up to half the span),
    # clear of the fittings at the towers.
    s = math.copysign(1.0, cfg.obstacle_x_m)
    if cfg.obstacle == "clamp":
        cfg.tower_offset_m = cfg.obstacle_x_m
    elif cfg.obstacle == "damper":
        cfg.tower_offset_m = cfg.obstacle_x_m + s * cfg.damper_clamp_m
    else:
        d = u(cfg.damper_clamp_m + OBSTACLE_HALF_M["damper"] + CLEAR_M, span / 2)
        cfg.tower_offset_m = float(d if u() < 0.5 else -d)
    cfg.tower_offset_m = float(cfg.tower_offset_m)
    # Weathered hot-dip galvanised steel: every coating turns a uniform matte grey zinc
    # patina within six months to two years (American Galvanizers Association, "Hot-Dip
    # Galvanized Coating Appearance"): grey 0.35 to 0.6, below the brighter new zinc;
    # weathered aluminium conductors 0.45 to 0.75.
    cfg.steel_gray = float(u(0.35, 0.6))
    cfg.conductor_gray = float(u(0.45, 0.75))
    # Trees beside the corridor: outside the outer conductor swung out 45 degrees by the wind
    # plus the clearance to trees (GB 50545-2010), within 150 m along the line.
    swing = string_length_m(fam, insulator) * math.sin(math.radians(45.0))
    corridor = max(abs(y) for y, _ in fam.phases) + swing + fam.tree_clearance_m
    trees = []
    for _ in range(int(rng.integers(0, N_TREE + 1))):
        sp = int(rng.integers(len(SPECIES)))
        h = float(u(*SPECIES_HEIGHT_M[SPECIES[sp]]))
        y = (corridor + 0.3 * h + u(0.0, 40.0)) * (1 if u() < 0.5 else -1)  # crown <= 0.3 h
        trees.append([float(u(-150.0, 150.0)), float(y), h, float(sp), float(u(0.0, 360.0))])
    cfg.trees = trees
    cfg.chassis_roll_deg = float(u(-10.0, 10.0))
    _place_robot(rng, cfg)
    _clear_near_damper(rng, cfg)


def relocate_obstacle(cfg: FrameConfig, x_m: float, rng: np.random.Generator) -> None:
    """Move the obstacle to ``x_m`` from the look point (the env puts it 0.5 to 0.7 m from
    the grasp point) and everything that stands where it is: the tower (at a clamp, or a
    damper distance beyond a damper), the robot beyond it, and a clamp's near damper clear
    of the grasp point (its distance drawn again from the same rule if not)."""
    cfg.obstacle_x_m = float(x_m)
    if cfg.obstacle == "none":
        return
    s = math.copysign(1.0, x_m)
    cfg.tower_offset_m = float(x_m if cfg.obstacle == "clamp" else x_m + s * cfg.damper_clamp_m)
    _place_robot(rng, cfg)
    _clear_near_damper(rng, cfg)


def frame_daylight(cfg: FrameConfig):
    """The :class:`sim.light.Daylight` of ``cfg`` (its drawn state of the sky)."""
    return daylight(cfg.sun_elevation_deg, cfg.cloud_cover, cfg.cloud_tau, cfg.sun_cover,
                    cfg.turbidity, cfg.visibility_m, cfg.fog_depth_m, cfg.ground_gray ** 2.2,
                    cfg.csr)


def light_bucket(cfg: FrameConfig, sun_angle_to_view_deg: float) -> str:
    """A coarse lighting class for accuracy breakdowns.

    backlight: the sun within 40 degrees of the view direction, up, and not behind a cloud
    (half its direct beam or more gets through); overcast: cloud cover above 0.6; low_sun:
    elevation under 20 degrees; harsh: the direct sun more than three quarters of the light
    (hard shadows); otherwise normal. The first that applies, in this order.
    """
    if (sun_angle_to_view_deg < 40.0 and cfg.sun_elevation_deg > 0
            and cfg.sun_transmittance >= 0.5):
        return "backlight"
    if cfg.cloud_cover > 0.6:
        return "overcast"
    if cfg.sun_elevation_deg < 20.0:
        return "low_sun"
    if cfg.direct_klx > 0.75 * cfg.ref_klx:
        return "harsh"
    return "normal"


def clutter_bucket(cfg: FrameConfig) -> str:
    """A coarse class of what stands around the wire, for accuracy breakdowns: "tower near"
    (the nearest tower's members within 5 m of the look point: every clamp and damper frame),
    "tower far" (a tower within 100 m), "open" (mid-span)."""
    d = abs(cfg.tower_offset_m)
    if d <= TOWER_NEAR_M:
        return "tower near"
    if d <= TOWER_FAR_M:
        return "tower far"
    return "open"


def weather_bucket(cfg: FrameConfig) -> str:
    """The frame's weather for breakdowns, the first that applies: dusk (the sun under 5
    degrees), fog (visibility under 1 km), wet (after rain), overcast (cloud cover above
    0.6), clear."""
    if cfg.sun_elevation_deg < 5.0:
        return "dusk"
    if cfg.visibility_m < 1000.0:
        return "fog"
    if cfg.wet:
        return "wet"
    if cfg.cloud_cover > 0.6:
        return "overcast"
    return "clear"
