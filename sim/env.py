"""``wiregrasp/GroundWireGrasp-v2``: the arm re-grasps the ground wire, as a Gymnasium env.

A thin shell over :class:`sim.frames.FrameMaker`'s scene (the same scene, light, surfaces and
sensor model as data sets A and B): each episode draws a :class:`~sim.config.FrameConfig` from
``self.np_random`` (lighting, wire age, obstacles, distractors, sensor) and the arm's start
relative to the wire (camera 120 to 300 mm below it, lateral ±80 mm, angle ±35 degrees; in one
episode in ten the wire starts out of view, 42 to 47 degrees to the side of the optical axis);

- The arm starts at least 20 mm clear of the wire (a start pose nearer is drawn again: the open
  clamp lever stands 0.18 m out from the camera, beside the groove, and would otherwise start
  hooked on the wire); ``start_clearance_mm`` in the reset's ``info["start"]``.
- Physics at 500 Hz, camera and control at 20 Hz (25 physics steps per ``step``).
- Action: joint-velocity targets, one per actuated joint in actuator order, normalised to
  [-1, 1] as fractions of the joint velocity limits of ``assets/robot/arm.xml``
  (``velocity_limit``, rad/s; :meth:`GroundWireGraspEnv.action_from_velocity` converts); they
  are integrated into the position actuators' references, kept inside the joint ranges.
- Observation (Dict): ``image`` (240, 320, 3) uint8, as the camera saw it; ``qpos`` and ``qvel``
  of the actuated joints (velocities clipped to 3 x their limits); ``range`` the gripper's
  rangefinders (m, -1 where nothing is hit, clipped at 50 m).
- ``info``: the oracle's ``theta_deg``, ``lambda_px`` and ``has_wire`` (docs/CONVENTIONS.md §1),
  ``depth_m``, ``width_px``, the reward terms, the grasp checks, ``set`` and the episode's
  randomised parameters (at reset); ``camera``, at reset and every step, the camera's state
  for that frame (:mod:`sim.camera`): ``exposure_s``, ``gain``, ``ae_error_ev`` (stops from the
  middle of the auto-exposure's stable region), ``yavg`` (its metered mean luma),
  ``motion_blur_px``, ``defocus_px`` (the circle of confusion at the wire), ``coc_sky_px``,
  ``saturated_fraction``, ``sun_flux_px``, the camera's speeds over the exposure
  (``cam_speed_mps``, ``cam_rate_radps``) and the breakdowns' buckets; empty without images.
- The camera: the auto-exposure runs frame by frame at the sensor's 30 frames/s on what the
  camera sees (its lag, its two-frame latency, its hunting when the sun enters the view), from
  a settled state on the first frame; the motion blur is the camera's actual motion over each
  frame's exposure (its pose at every physics step); the sensor noise is drawn afresh for
  every frame from a generator of (the episode's ``noise_seed``, the step), so a seed gives
  the same episode and no draw of ``self.np_random`` depends on the images.
- ``info["fittings"]`` at reset: the fittings beside the grasp point that a line robot's record
  of its line has (it crossed them; their layout at a tower is in the line's records): each
  obstacle body (the dampers, the suspension clamp) with a part within 1.5 m of the grasp
  point along the wire, as ``body`` and ``ends_base_m``, the two points on the wire's axis
  between which it stands (its collision geoms' bounding boxes projected on the axis), in the
  arm base's frame (m).
- ``reset(options={"set": "A"|"B", "images": False})``: ``set`` fixes the data set's conditions;
  ``images=False`` plays the episode without the camera image (``obs["image"]`` black), for
  feature sources that do not look at it (the oracle, the rangefinders).  The segmentation pass
  still runs (the oracle counts the wire's visible pixels), physics, rangefinders and labels are
  the same, and no random draw depends on it, so the episode is the same, about four times as
  fast (a control step 4.4 ms against 17.4 ms, ``wiregrasp bench --only loop`` on the shared
  2-core machine; its stage table has the cost of each part of a step).  Any other option is
  a ValueError (a misspelt one would silently give another episode).
- Reward: ``-|λ|/160 - |θ|/90`` (alignment) ``- |d - d*|/0.3`` (approach to the seated distance
  d* of the camera from the wire axis) ``+ 10`` once the grasp holds; terms in ``info``.
- Terminates when the grasp holds or the arm touches an obstacle; truncates after 20 s of
  simulated time. The grasp holds when, at every physics step (500 Hz) for 0.5 s without a
  break, the clamp is closed on the wire (at least the robot model's ``clamp_closed_rad``,
  1.56 rad: its stop on a seated wire is pi/2), the wire touches both jaws (the groove and the
  clamp's roller) at that same instant, and the wire is seated: its axis within 3 mm and 3
  degrees of the groove's. ``info``: the contacts, seat and clamp angle of the last physics
  step, ``holding_s``, ``success`` and ``obstacle_contact`` (any physics step of the 25).

The hanging robot
-----------------
``GroundWireGraspEnv(dynamics="hanging")`` (``gym.make(sim.ENV_ID, dynamics="hanging")``)
hangs the robot on the wire (:mod:`sim.hanging`): the arm's base and the chassis on a carrier
that rolls about the wire and pitches at its wheels, the wind through MuJoCo's fluid forces,
the wire's aeolian vibration at the grasp point.  Then ``reset`` also takes ``wind_mps`` (the
mean wind at the robot, m/s; 0 is calm; omitted, drawn from calm to 10.7 m/s) and
``wind_direction_deg`` (where it blows, from the wire's axis; omitted, drawn); the observation
adds ``imu`` (``imu_names``: roll and pitch, rad; gyro, rad/s; accelerometer, m/s²; with
noise); ``info["hanging"]`` at reset has the episode's draws and the robot's pendulum estimate,
and ``info["arm_mount_quat"]`` the arm's base's orientation on the chassis (w, x, y, z: the
frame whose roll and pitch the IMU reads), which a robot's calibration knows.
In both dynamics ``info`` has ``wind_mps``, ``wind_speed_now_mps``, ``chassis_roll_deg``,
``chassis_pitch_deg`` and ``wire_offset_mm`` (the wire's displacement at the grasp point) at
every step: zero in the fixed world, which refuses the wind options.  The hanging world's
draws come after the fixed world's: a seed gives the same scene and start in both.

What a controller may read
--------------------------
The observation, ``info``, ``metadata["render_fps"]`` (the control rate), the action space,
:meth:`GroundWireGraspEnv.action_from_velocity`, and these read-only attributes of the robot
(fixed for the env's life; ``controller.loop`` reads nothing else):

- ``seated_depth_m``: the distance d* from the camera to the axis of a wire seated in the
  groove (the gripper is rigid on the camera);
- ``range_names``: the names of the readings in ``obs["range"]``, in order (the robot model's
  rangefinder names).
- ``imu_names``: the names of the readings in ``obs["imu"]`` (empty in the fixed world);
- ``dynamics``: ``"fixed"`` or ``"hanging"``.

and it may call :meth:`GroundWireGraspEnv.run_while_drawing` to have its vision run during
the next step, on the thread that steps the env, while the renderer draws.

The robot's own gripper in view is the same in every frame (it is rigid on the camera): its
pixels are the shipped self mask ``assets/robot/self_mask.png`` (``sim.selfmask``), which every
vision method disregards.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from conventions import IMAGE_WIDTH

from . import camera as cam
from .config import SETS, GenerationOptions, relocate_obstacle
from .frames import FrameMaker
from .hanging import IMU_LOW, IMU_NAMES, HangingRobot
from .labels import oracle_label, wire_line_label
from .scene import ARM_PREFIX, WIRE_HEIGHT_M, SceneOptions

__all__ = ["GroundWireGraspEnv", "StartPoseError", "CONTROL_HZ", "PHYSICS_HZ", "EPISODE_S",
           "HOLD_S", "SEAT_TOL_M", "SEAT_TOL_DEG"]

CONTROL_HZ = 20
PHYSICS_HZ = 500
EPISODE_S = 20.0
HOLD_S = 0.5
START_CLEARANCE_M = 0.02  # start poses with the arm nearer the wire than this are drawn again
MAX_START_DRAWS = 200  # a reset that finds no clear start pose in this many draws is an error
SEAT_TOL_M = 0.003
SEAT_TOL_DEG = 3.0
SUCCESS_BONUS = 10.0
# Reward scales: each term is about -1 at the far end of what an episode meets.
REWARD_LAMBDA_PX = IMAGE_WIDTH / 2  # the wire at the image's edge
REWARD_THETA_DEG = 90.0  # the wire across the image
REWARD_DEPTH_M = 0.3  # the farthest start is 300 mm below the wire
REWARD_NO_WIRE = -2.0  # out of view: as bad as λ and θ both at the end of their scales
# The start posture: elbow folded more than in the `home` keyframe, so that a wire up to 300 mm
# above the camera is within reach, and the gripper 0.16 m out from the base's yaw axis, so
# that the base yaw moves the camera sideways (with the gripper over the yaw axis, base yaw and
# wrist roll turn about nearly the same line and one direction of motion is lost).
READY_POSTURE = {"shoulder_pitch": 0.3, "elbow_pitch": -1.8, "wrist_pitch": 1.5}
QVEL_BOUND = 3.0  # observed joint velocities are clipped to 3 x the velocity limits
RANGE_MAX_M = 50.0  # observed ranges are clipped here (the ground is 10 m away)


RESET_OPTIONS = ("set", "images", "wind_mps", "wind_direction_deg")  # see the docstring
# The fittings the robot knows beside the grasp point: those within this far along the wire
# (the arm reaches about 0.7 m; a fitting farther off cannot be met)
FITTINGS_RANGE_M = 1.5
DYNAMICS = ("fixed", "hanging")


class StartPoseError(RuntimeError):
    """No start pose clear of the wire could be drawn; the message says what to change."""


class GroundWireGraspEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(self, render_mode: str | None = None, wire_set: str | None = None,
                 no_view_fraction: float = 0.1, dynamics: str = "fixed"):
        if dynamics not in DYNAMICS:
            raise ValueError(f"dynamics must be one of {DYNAMICS}, got {dynamics!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r} is not supported; use 'rgb_array'")
        if wire_set not in (None, *SETS):
            raise ValueError(f"wire_set must be None (either, per episode) or one of {SETS}")
        self.render_mode = render_mode
        self.wire_set = wire_set
        self.no_view_fraction = float(no_view_fraction)
        #: "fixed": the arm's base welded to the world, the wire still (the default);
        #: "hanging": the robot hangs on the wire and swings, the wind blows, the wire
        #: vibrates (:mod:`sim.hanging`)
        self.dynamics = dynamics
        gen = GenerationOptions()
        self._maker = FrameMaker(gen, SceneOptions(width=gen.width, height=gen.height,
                                                   hanging=dynamics == "hanging"))
        sc = self._maker.scene
        m = sc.model
        if round(1.0 / m.opt.timestep) != PHYSICS_HZ:
            raise ValueError(f"the scene's timestep is {m.opt.timestep}; expected 1/{PHYSICS_HZ}")
        self._substeps = PHYSICS_HZ // CONTROL_HZ
        self._act_joint = m.actuator_trnid[:, 0].copy()
        self._qadr = m.jnt_qposadr[self._act_joint]
        self._vadr = m.jnt_dofadr[self._act_joint]
        self._lo, self._hi = m.jnt_range[self._act_joint].T.copy()
        self.velocity_limit = np.array([self._numeric(
            "velocity_limit_" + m.joint(j).name.removeprefix(ARM_PREFIX))
                                        for j in self._act_joint])
        n = len(self._act_joint)
        self.action_space = spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
        n_range = len(sc.fan_sensors) + (sc.range_sensor is not None)
        self.observation_space = spaces.Dict({
            "image": spaces.Box(0, 255, (sc.intrinsics.height, sc.intrinsics.width, 3),
                                dtype=np.uint8),
            "qpos": spaces.Box(self._lo.astype(np.float32), self._hi.astype(np.float32),
                               dtype=np.float32),
            "qvel": spaces.Box(-(QVEL_BOUND * self.velocity_limit).astype(np.float32),
                               (QVEL_BOUND * self.velocity_limit).astype(np.float32),
                               dtype=np.float32),
            "range": spaces.Box(-1.0, RANGE_MAX_M, (n_range,), dtype=np.float32),
            **({"imu": spaces.Box(IMU_LOW, -IMU_LOW, dtype=np.float32)}
               if dynamics == "hanging" else {}),
        })
        #: the hanging robot's physics (None in the fixed world) and the names of the
        #: readings in ``obs["imu"]``
        self._hanging = HangingRobot(m) if dynamics == "hanging" else None
        self.imu_names = list(IMU_NAMES) if self._hanging else []
        name = lambda t, s: mujoco.mj_name2id(m, t, ARM_PREFIX + s)  # noqa: E731
        self._clamp_joint = name(mujoco.mjtObj.mjOBJ_JOINT, "clamp")
        self._clamp_qadr = m.jnt_qposadr[self._clamp_joint]
        #: the clamp is closed on the wire from this angle on (the robot model's numeric)
        self.clamp_closed_rad = self._numeric("clamp_closed_rad")
        self._groove_site = name(mujoco.mjtObj.mjOBJ_SITE, "groove_center")
        geom_names = [m.geom(i).name for i in range(m.ngeom)]
        self._wire_geom = geom_names.index("wire_collision")
        self._groove_geoms = {i for i, g in enumerate(geom_names)
                              if g.startswith(ARM_PREFIX + "groove_jaw_")}
        self._clamp_geoms = {i for i, g in enumerate(geom_names)
                             if g.startswith(ARM_PREFIX + "clamp_jaw_")}
        arm_bodies = {b for b in range(m.nbody) if m.body(b).name.startswith(ARM_PREFIX)}
        self._arm_geoms = {i for i in range(m.ngeom) if m.geom_bodyid[i] in arm_bodies}
        self._arm_collision_geoms = sorted(
            i for i in self._arm_geoms if m.geom_contype[i] or m.geom_conaffinity[i])
        self._obstacle_bodies = {sc.parkable["damper"], sc.parkable["damper_b"],
                                 sc.parkable["clamp"], sc.parkable["chassis"]}
        self.seated_depth_m = self._seated_depth()
        #: names of the readings in ``obs["range"]``, in order (the robot model's sensor names)
        self.range_names = (["range"] if sc.range_sensor is not None else []) + [
            n.removeprefix(ARM_PREFIX) for n in sc.fan_names]
        self._ready_qpos = sc.home_qpos.copy()
        for joint, value in READY_POSTURE.items():
            self._ready_qpos[m.jnt_qposadr[name(mujoco.mjtObj.mjOBJ_JOINT, joint)]] = value
        self._cfg = None
        self._image = None
        self._while_drawing = None
        self._images = True
        self._ae: cam.AutoExposure | None = None
        self._poses: list[np.ndarray] = []  # the camera's pose (CV) after each physics step
        self._wire_z: list[float] = []  # the wire's rise at the grasp point (m), the same
        self._step_index = 0
        self._sensor_frames = 0  # sensor frames (30 frames/s) exposed so far
        #: seconds of the stages of the last step (physics, colour and id passes, sky,
        #: sensor model, labels), for ``wiregrasp bench``; not part of the observation
        self.last_timings: dict[str, float] = {}

    # ------------------------------------------------------------------ helpers
    def _numeric(self, name: str) -> float:
        m = self._maker.scene.model
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, ARM_PREFIX + name)
        if i < 0:
            raise ValueError(f"the robot model has no numeric {name!r}")
        return float(m.numeric_data[m.numeric_adr[i]])

    def _seated_depth(self) -> float:
        """Distance from the camera to the axis of a wire seated in the groove (d*)."""
        sc = self._maker.scene
        m, d = sc.model, sc.data
        d.qpos[:] = sc.home_qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        return float(np.linalg.norm(d.site_xpos[self._groove_site] - d.cam_xpos[sc.camera_id]))

    def _start_pose(self, rng: np.random.Generator) -> tuple[np.ndarray, dict]:
        """The camera's start pose (MuJoCo convention, 4x4): below the wire, looking up; and
        its parameters.

        Out-of-view starts are 120 to 150 mm below the wire and to the side, with the wire 42
        to 47 degrees off the optical axis (the half field of view across the image is 37.6
        degrees): 108 to 160 mm.  Farther, the arm cannot always align with the optical axis
        kept vertical (its wrist meets the forearm).
        """
        in_view = not rng.uniform() < self.no_view_fraction
        if in_view:
            below = rng.uniform(0.12, 0.30)
            lateral = rng.uniform(-0.08, 0.08)
        else:
            below = rng.uniform(0.12, 0.15)
            off_axis = np.radians(rng.uniform(42.0, 47.0))
            lateral = below * np.tan(off_axis) * rng.choice([-1.0, 1.0])
        angle_deg = rng.uniform(-35.0, 35.0)
        angle = np.radians(angle_deg)
        along = np.array([np.cos(angle), np.sin(angle), 0.0])  # image "up" (camera +y)
        z_cam = np.array([0.0, 0.0, -1.0])  # MuJoCo cameras look along -z: up
        x_cam = np.cross(along, z_cam)
        T = np.eye(4)
        T[:3, :3] = np.stack([x_cam, along, z_cam], axis=1)
        T[:3, 3] = [0.0, lateral, WIRE_HEIGHT_M - below]
        params = {"start_below_m": float(below), "start_lateral_m": float(lateral),
                  "start_angle_deg": float(angle_deg), "start_in_view": bool(in_view)}
        return T, params

    def _oracle(self, seg: np.ndarray, T: np.ndarray) -> dict:
        sc = self._maker.scene
        point, direction = sc.wire_axis_world()
        lab = wire_line_label(T, point, direction, sc.wire_radius_m, sc.intrinsics)
        visible = int(np.isin(seg, sc.wire_geom_ids).sum())
        wire = oracle_label(lab, visible)
        return {**wire, "depth_m": float(lab.depth_m), "visible_wire_px": visible}

    def _arm_wire_clearance(self) -> float:
        """The smallest distance between the arm's collision geoms and the wire (m)."""
        m, d = self._maker.scene.model, self._maker.scene.data
        best = np.inf
        fromto = np.zeros(6)
        for g in self._arm_collision_geoms:
            best = min(best, mujoco.mj_geomDistance(m, d, g, self._wire_geom, 0.2, fromto))
        return float(best)

    def _fittings(self) -> list[dict]:
        """The fittings beside the grasp point, as the robot's record of the line has them:
        for each obstacle body with collision geoms within ``FITTINGS_RANGE_M`` of the grasp
        point along the wire, the two points on the wire's axis between which it stands
        (its collision geoms' boxes projected on the axis), in the arm base's frame (m)."""
        sc = self._maker.scene
        m, d = sc.model, sc.data
        g = self._wire_geom
        o = d.geom_xpos[g].copy()  # the grasp point on the wire's axis
        u = d.geom_xmat[g].reshape(3, 3)[:, 2].copy()  # the wire's axis (the capsule's z)
        R_base = d.xmat[sc.arm_base_id].reshape(3, 3)
        p_base = d.xpos[sc.arm_base_id]
        out = []
        for b in sorted(self._obstacle_bodies):
            lo, hi = np.inf, -np.inf
            for k in np.flatnonzero(m.geom_bodyid == b):
                if not (m.geom_contype[k] or m.geom_conaffinity[k]):
                    continue
                R = d.geom_xmat[k].reshape(3, 3)
                centre = d.geom_xpos[k] + R @ m.geom_aabb[k, :3]
                s = float((centre - o) @ u)
                half = float(np.abs(R.T @ u) @ m.geom_aabb[k, 3:])
                lo, hi = min(lo, s - half), max(hi, s + half)
            if lo > hi or min(abs(lo), abs(hi)) > FITTINGS_RANGE_M and lo * hi > 0:
                continue
            ends = [R_base.T @ (o + s * u - p_base) for s in (lo, hi)]
            out.append({"body": m.body(b).name,
                        "ends_base_m": [[float(x) for x in e] for e in ends]})
        return out

    def _contacts(self) -> dict:
        d = self._maker.scene.data
        m = self._maker.scene.model
        groove = clamp = obstacle = False
        for k in range(d.ncon):
            c = d.contact[k]
            pair = {int(c.geom1), int(c.geom2)}
            if self._wire_geom in pair:
                groove |= bool(pair & self._groove_geoms)
                clamp |= bool(pair & self._clamp_geoms)
            if pair & self._arm_geoms and any(m.geom_bodyid[g] in self._obstacle_bodies
                                             for g in pair):
                obstacle = True
        return {"groove_contact": groove, "clamp_contact": clamp, "obstacle_contact": obstacle}

    def _seating(self) -> tuple[float, float]:
        """(distance mm, angle deg) of the groove's axis from the wire's axis."""
        sc = self._maker.scene
        d = sc.data
        p = d.site_xpos[self._groove_site]
        ax = d.site_xmat[self._groove_site].reshape(3, 3)[:, 0]
        point, direction = sc.wire_axis_world()
        off = p - point
        dist = np.linalg.norm(off - (off @ direction) * direction)
        ang = np.degrees(np.arccos(np.clip(abs(ax @ direction), -1, 1)))
        return 1000.0 * float(dist), float(ang)

    def _observe(self) -> tuple[dict, dict, dict]:
        sc = self._maker.scene
        d = sc.data
        t0 = time.perf_counter()
        hook, self._while_drawing = self._while_drawing, None
        image, seg, T, state = self._maker.render_camera(
            self._cfg, image=self._images, while_drawing=hook, exposure=self._exposure,
            motion=self._motion, frame_index=self._step_index, wire_sweep=self._wire_sweep)
        t1 = time.perf_counter()
        self._image, self._seg = image, seg
        central, fan = sc.rangefinder_readings()
        readings = np.concatenate([[central], fan]) if sc.range_sensor is not None else fan
        obs = {
            "image": image,
            "qpos": np.clip(d.qpos[self._qadr], self._lo, self._hi).astype(np.float32),
            "qvel": np.clip(d.qvel[self._vadr], -QVEL_BOUND * self.velocity_limit,
                            QVEL_BOUND * self.velocity_limit).astype(np.float32),
            "range": np.clip(readings, -1.0, RANGE_MAX_M).astype(np.float32),
        }
        if self._hanging is not None:
            obs["imu"] = self._hanging.imu.read(d, self._cfg.noise_seed, self._step_index)
        oracle = self._oracle(seg, T)
        camera = {}
        if state:
            defocus = float(cam.coc_px(oracle["depth_m"], self._cfg.focus_m, sc.intrinsics.f,
                                       self._cfg.f_number))
            camera = {**self._maker.camera_labels(state, defocus), **self._speeds}
        self.last_timings = {**self.last_timings, **self._maker.last_timings,
                             "camera_s": t1 - t0, "labels_s": time.perf_counter() - t1}
        return obs, oracle, camera

    def _exposure(self, meter: cam.Meter, unit_scale: float) -> cam.Exposure:
        """This frame's exposure: the auto-exposure run over the sensor frames (30 frames/s)
        since the last frame, on what the camera sees now; on the episode's first frame, a
        settled auto-exposure (at the config's place in its stable region)."""
        if self._ae is None:
            self._ae = cam.AutoExposure(meter.scale_for(cam.band_luma(self._cfg.ae_band)),
                                        unit_scale)
        self._ae.unit_scale = unit_scale
        due = int(np.floor(self._t * cam.FRAME_RATE_HZ + 1e-9)) + 1
        e = None
        while self._sensor_frames < due:
            e = self._ae.frame(meter)
            self._sensor_frames += 1
        if e is None:  # no sensor frame since the last: the same exposure again
            e = self._ae.exposure()
        return e

    def _motion(self, exposure_s: float) -> np.ndarray | None:
        """The camera's end pose in its pose at the exposure's start (its poses at every
        physics step of the last control step, interpolated), and its speeds over it."""
        self._speeds = {"cam_speed_mps": 0.0, "cam_rate_radps": 0.0}
        poses = self._poses
        if len(poses) < 2:
            return None
        h = self._maker.scene.model.opt.timestep
        back = min(exposure_s / h, len(poses) - 1.0)
        k = int(np.floor(back))
        end = poses[-1]
        a, b = poses[-1 - k - (1 if back > k else 0)], poses[-1 - k]
        start = cam.interpolate_pose(b, a, back - k) if back > k else b
        T_se = cam.relative_pose(start, end)
        if exposure_s > 0:
            self._speeds = {
                "cam_speed_mps": float(np.linalg.norm(T_se[:3, 3]) / exposure_s),
                "cam_rate_radps": float(np.linalg.norm(cam.rotation_vector(T_se[:3, :3]))
                                        / exposure_s)}
        return T_se

    def _wire_sweep(self, exposure_s: float) -> tuple[float, float] | None:
        """The lowest and highest the wire was over the exposure relative to its place now
        (m, vertical; its place after every physics step of the last control step,
        interpolated), or None when it did not move (the fixed world, a still wire)."""
        zs = self._wire_z
        if self._hanging is None or len(zs) < 2 or exposure_s <= 0:
            return None
        h = self._maker.scene.model.opt.timestep
        t = (np.arange(len(zs)) - (len(zs) - 1)) * h
        at = np.linspace(-min(exposure_s, -t[0]), 0.0, 17)
        z = np.interp(at, t, zs) - zs[-1]
        return float(z.min()), float(z.max())

    def _wind_option(self, options: dict | None, key: str, what: str,
                     low: float = -np.inf) -> float | None:
        """``options[key]`` checked: a finite number >= ``low`` (None when absent); only a
        hanging robot has a wind."""
        value = (options or {}).get(key)
        if value is None:
            return None
        if self._hanging is None:
            raise ValueError(f"options[{key!r}] needs the hanging robot: make the env with "
                             "dynamics='hanging' (the fixed world has no wind)")
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not np.isfinite(value) or value < low):
            raise ValueError(f"options[{key!r}] must be {what}, got {value!r}")
        return float(value)

    def _check_open(self) -> None:
        if self._maker is None:
            raise RuntimeError("this env is closed; make a new one (gym.make(sim.ENV_ID))")

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._check_open()
        unknown = sorted(set(options or {}) - set(RESET_OPTIONS), key=str)
        if unknown:  # a misspelt option would silently give another episode
            raise ValueError(f"unknown reset option(s) {unknown}; the options are "
                             f"{', '.join(RESET_OPTIONS)}")
        wind = self._wind_option(options, "wind_mps", "a wind speed >= 0 m/s", 0.0)
        heading = self._wind_option(options, "wind_direction_deg", "an angle in degrees")
        super().reset(seed=seed)
        self._while_drawing = None
        rng = self.np_random
        drawn = SETS[int(rng.integers(len(SETS)))]  # drawn always: the same draws follow
        set_name = (options or {}).get("set") or self.wire_set or drawn
        self._images = bool((options or {}).get("images", True))
        if set_name not in SETS:
            raise ValueError(f"options['set'] must be one of {SETS}, got {set_name!r}")
        cfg = self._maker.sample(rng, set_name)
        # the obstacle 0.5 to 0.7 m from the grasp point, and with it what stands where it
        # stands (the tower, the robot beyond it)
        relocate_obstacle(cfg, float(np.sign(cfg.obstacle_x_m) * rng.uniform(0.5, 0.7)), rng)
        cfg.look_x_m = 0.0
        self._cfg = cfg
        sc = self._maker.scene
        m, d = sc.model, sc.data
        self._maker.apply_world(cfg)
        sc.wire_offset = np.zeros(3)
        mujoco.mj_resetData(m, d)
        for draws in range(1, MAX_START_DRAWS + 1):  # clear of the wire, the clamp lever too
            T_start, start = self._start_pose(rng)
            start["start_redraws"] = draws - 1
            sc.set_camera_pose(T_start, self._ready_qpos)
            mujoco.mj_forward(m, d)
            clearance = self._arm_wire_clearance()
            if clearance >= START_CLEARANCE_M:
                break
        else:
            raise StartPoseError(
                f"no start pose {1000 * START_CLEARANCE_M:.0f} mm clear of the wire in "
                f"{MAX_START_DRAWS} draws (reset seed {seed}): the start ranges leave the arm "
                "no room; widen them or lower START_CLEARANCE_M")
        start["start_clearance_mm"] = 1000.0 * clearance
        hanging = {}
        if self._hanging is not None:  # drawn after the still world's draws: the same start
            hanging = self._hanging.draw(rng, wind, cfg.gw_catenary_m, abs(cfg.obstacle_x_m),
                                         heading)
            hanging.update(self._hanging.apply(cfg.look_x_m + cfg.chassis_x_m,
                                               cfg.gw_catenary_m, abs(cfg.obstacle_x_m)))
            self._wire_rest = m.body_pos[sc.wire_piece_ids].copy()
            self._hanging.settle_wire(d)
            self._follow_wire()
            # The episode's config records the draws as a still frame of the hanging robot
            # records its own (sim.config.FrameConfig): the wire's phase at the start.
            vib = self._hanging.vibration
            cfg.wind_mps = hanging["wind_mps"]
            cfg.wind_direction_deg = hanging["wind_direction_deg"]
            cfg.vibration_hz = vib.frequency_hz
            cfg.vibration_amplitude_mm = 1000.0 * vib.amplitude_m
            cfg.vibration_phase_deg = float(np.degrees(vib.phase_rad - np.pi / 2) % 360.0)
        self._q_ref = d.qpos[self._qadr].copy()
        d.ctrl[:] = self._q_ref
        mujoco.mj_forward(m, d)
        mount = {}
        fittings = self._fittings()
        if self._hanging is not None:
            hanging.update(self._hanging.pendulum(d))
            mount = {"arm_mount_quat": self._hanging.arm_mount_quat(d, sc.arm_base_id)}
        self._t = 0.0
        self._held = 0.0
        self.last_timings = {}
        self._ae = None
        self._poses = []
        self._wire_z = []
        self._step_index = 0
        self._sensor_frames = 0
        self._speeds = {}
        obs, oracle, camera = self._observe()
        info = {**oracle, "set": set_name, "start": start, "config": cfg.row(),
                "camera": camera, "hanging": hanging, "fittings": fittings, **mount,
                **self._motion_info()}
        return obs, info

    def step(self, action):
        self._check_open()
        if self._cfg is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self._q_ref.shape or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be {self._q_ref.shape[0]} finite numbers in [-1, 1]")
        a = np.clip(a, -1.0, 1.0) * self.velocity_limit
        sc = self._maker.scene
        m, d = sc.model, sc.data
        dt = 1.0 / CONTROL_HZ
        self._q_ref = np.clip(self._q_ref + a * dt, self._lo, self._hi)
        d.ctrl[:] = self._q_ref
        # The grasp is judged at every physics step: the clamp closed on the wire, both jaws
        # touching it at the same instant and the wire seated, without a break for HOLD_S.
        n = self._substeps
        if self._hanging is not None:  # a finer step while the clamp is at work
            n *= self._hanging.resolve(self._hanging.clamp_at_work(d))
        h = m.opt.timestep
        obstacle = False
        t0 = time.perf_counter()
        self._poses = [self._maker.camera_pose_cv()]
        self._wire_z = [float(sc.wire_offset[2])] if self._hanging is not None else []
        for k in range(n):
            if self._hanging is not None:
                self._hanging.drive(d, self._t + k * h)
            mujoco.mj_step(m, d)
            if self._hanging is not None:
                self._follow_wire()
                self._wire_z.append(float(sc.wire_offset[2]))
            self._poses.append(self._maker.camera_pose_cv())
            contacts = self._contacts()
            obstacle |= contacts["obstacle_contact"]
            closed = d.qpos[self._clamp_qadr] >= self.clamp_closed_rad
            grasping = closed and contacts["groove_contact"] and contacts["clamp_contact"]
            if grasping:
                seat_mm, seat_deg = self._seating()
                grasping = seat_mm <= 1000 * SEAT_TOL_M and seat_deg <= SEAT_TOL_DEG
            self._held = self._held + h if grasping else 0.0
        self._t += dt
        self._step_index += 1
        if self._hanging is not None:
            self._hanging.advance_wind(dt)
        self.last_timings = {"physics_s": time.perf_counter() - t0}
        obs, oracle, camera = self._observe()
        seat_mm, seat_deg = self._seating()
        success = self._held >= HOLD_S - 1e-9
        if oracle["has_wire"]:
            align = (-abs(oracle["lambda_px"]) / REWARD_LAMBDA_PX
                     - abs(oracle["theta_deg"]) / REWARD_THETA_DEG)
        else:
            align = REWARD_NO_WIRE
        approach = -abs(oracle["depth_m"] - self.seated_depth_m) / REWARD_DEPTH_M
        terms = {"align": align, "approach": approach,
                 "success": SUCCESS_BONUS if success else 0.0}
        reward = float(sum(terms.values()))
        terminated = bool(success or obstacle)
        truncated = bool(not terminated and self._t >= EPISODE_S - 1e-9)
        info = {**oracle, **contacts, "obstacle_contact": obstacle, "reward_terms": terms,
                "seat_mm": seat_mm, "seat_deg": seat_deg, "clamp_closed": bool(closed),
                "clamp_rad": float(d.qpos[self._clamp_qadr]), "holding_s": self._held,
                "success": bool(success), "time_s": self._t, "camera": camera,
                **self._motion_info()}
        return obs, reward, terminated, truncated, info

    def _follow_wire(self) -> None:
        """The wire's drawn pieces (its stranded mesh, a broken strand) and its axis for the
        labels and the seat, where the wire's slide has moved it."""
        sc = self._maker.scene
        offset = self._hanging.wire_offset(sc.data)
        sc.model.body_pos[sc.wire_piece_ids] = self._wire_rest + offset
        sc.wire_offset = offset

    def _motion_info(self) -> dict:
        """The wind and the chassis's swing now (calm and level in the fixed world)."""
        hr = self._hanging
        if hr is None:
            return {"wind_mps": 0.0, "wind_speed_now_mps": 0.0, "chassis_roll_deg": 0.0,
                    "chassis_pitch_deg": 0.0, "wire_offset_mm": 0.0}
        d = self._maker.scene.data
        return {"wind_mps": hr.wind.mean_mps, "wind_speed_now_mps": hr.wind.speed_mps,
                "chassis_roll_deg": hr.roll_deg(d), "chassis_pitch_deg": hr.pitch_deg(d),
                "wire_offset_mm": 1000.0 * float(self._maker.scene.wire_offset[2])}

    def run_while_drawing(self, fn: Callable[[], None] | None) -> None:
        """Run ``fn()`` once during the next :meth:`step`, on the calling thread, while the
        renderer draws that step's frame (after physics; None: nothing).  ``fn`` must not
        touch the env; it is how a controller's vision works on the previous frame without
        a thread of its own contending with the env's for Python's lock.  ``reset`` drops
        a pending ``fn``."""
        self._while_drawing = fn

    def action_from_velocity(self, qdot: np.ndarray) -> np.ndarray:
        """The normalised action for joint velocities ``qdot`` (rad/s), clipped to the limits."""
        return np.clip(np.asarray(qdot) / self.velocity_limit, -1, 1).astype(np.float32)

    def render(self):
        if self.render_mode == "rgb_array":
            return None if self._image is None else self._image.copy()
        return None

    def close(self):
        if getattr(self, "_maker", None) is not None:
            self._maker.close()
            self._maker = None
