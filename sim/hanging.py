"""The robot hangs on the wire: its swing, the wind, the wire's aeolian vibration, its IMU.

The still world of sets A and B welds the arm's base to the world and holds the wire still.
Here (``GroundWireGraspEnv(dynamics="hanging")``, :class:`sim.scene.SceneOptions`'s
``hanging``) the arm's base and the chassis sit on a *carrier* that hangs from the wire by its
wheels: a hinge about the wire's axis (the chassis rolls freely about the wire its grooved
wheels sit on) and a stiff hinge across it at the wheels (it pitches only as far as the taut
wire lets its two wheels part in height).  Everything that moves the carrier is MuJoCo's own
physics: the arm's reaction forces as it moves, gravity on the arm wherever it reaches, the
wind's drag through MuJoCo's fluid forces (``model.opt.wind``, ``density``, ``viscosity``; the
inertia-box model on every moving body).  The wire's own motion is its aeolian vibration: the
wire at the grasp point is a slide driven by the wind at every physics step.

The figures and where they come from (docs/world.md "The hanging robot"):

- **The robot** (:data:`ROBOT_MASS_KG`, the chassis with its other arm and batteries, the
  off-line arm apart, whose 4.36 kg are its own links): 30 kg, its centre of mass
  :data:`COM_BELOW_WIRE_M` 0.25 m under the wire (a line robot is balanced to hang level
  under the wire it rides), its inertia that of a uniform box of the chassis's envelope
  (:data:`ROBOT_BOX_M`).  These are assumptions of this model, in the range of two-arm
  ground-wire robots; no datasheet was at hand to take them from.
- **Roll damping**: a damping ratio :data:`ROLL_DAMPING_RATIO` 0.05 of the pendulum (the
  wheels' rolling friction and the wire's torsion; assumed).
- **Pitch**: two wheels :data:`WHEEL_HALF_BASE_M` either side of the chassis's middle on a
  wire under tension T: pitching by phi kinks the wire by phi at each wheel, a vertical
  force T phi there, so the stiffness is 2 l T.  T = H / w x w = ``gw_catenary_m`` x the
  wire's weight per metre (:data:`GW_MASS_KG_PER_M`, a 16 mm earth wire); damping ratio 0.05.
- **The wind**: the mean speed at the robot, ``wind_mps``, drawn per episode uniformly from
  calm to :data:`WORK_WIND_LIMIT_MPS`, 10.7 m/s, the top of Beaufort force 5, above which
  live-line work is not done (DL 409 / GB 26859, "wind above force 5"); its direction
  uniform.  Gusts along it: a first-order (Ornstein-Uhlenbeck) process with the standard
  deviation of IEC 61400-1's normal turbulence model, sigma = I_ref (0.75 V + 5.6),
  I_ref = 0.16 (class A), and the integral time of the Kaimal spectrum's length scale,
  L = 8.1 x 0.7 z at the wire's height z (:data:`WIRE_HEIGHT_ABOVE_GROUND_M`), T = L / V.
- **Aeolian vibration**: vortices shed at the Strouhal frequency f = 0.185 V / d of the wind
  across the wire; a standing wave whose loops are c / (2 f) long (c = sqrt(g H / w), the
  wave speed), with an antinode amplitude, peak to peak, up to one diameter in the aeolian
  wind range 1 to 7 m/s and none outside it (EPRI, *Transmission Line Reference Book:
  Wind-Induced Conductor Motion*, the "Orange Book"); drawn per episode as a fraction of
  that, uniform (a damper near the grasp point, or a clamp, holds it lower).  The grasp
  point is ``x0`` from the obstacle (a clamp or a damper, a node): its free amplitude is
  ``A |sin(pi x0 / loop)|``.  The motion is vertical (the shed vortices' lift is across the
  wind and the wire); the view's piece of wire moves rigidly with it (over the camera's
  +-0.25 m, the mode's slope is below 1 degree).
- **The wire at the grasp point** is a slide (``wire_z``): the mass of the wire between the
  node and the grasp point, ``m_l x0``; the stiffness that puts its resonance at f (or, with
  no vibration, the tension's T / x0 toward the node); the damping of the waves it sends
  along the wire both ways, 2 sqrt(T m_l) (a string's impedance on either side); and the
  wind's drive at f that gives the free amplitude.  So the arm that pushes on the wire or
  clamps it changes the wire's motion as a real grasp does (it loads the wave), and a calm
  wire still gives a little under the arm.
- **The wire's contacts**: steel rollers on an aluminium-clad wire are stiff; MuJoCo's default
  contact (a time constant of 0.02 s) is slower than the wire's 12 to 81 Hz vibration, and the
  vibrating wire passed up to 6 mm into the groove's rollers.  The wire's contacts take the
  stiffest contact the 2 ms step integrates stably, a time constant of two steps (MuJoCo's
  documented lower bound), and the wire's geom sets them (its priority).  That is a contact of
  about 40 Hz, too slow for a wire driven at 60 Hz and more: the clamp's lever passed through
  such a wire as it closed.  So while the clamp is at work (off its open stop by
  :data:`CLAMP_OFF_STOP_RAD`) the physics step is divided by :data:`FINE_DIVISION` (0.5 ms,
  its contacts at 1 ms: a contact of about 160 Hz, twice the highest Strouhal frequency of the
  drawn winds), :meth:`HangingRobot.resolve`.  The approach keeps the 2 ms step: the loop's
  thresholds ("pressed in", the clamp's closed angle) were set with its contact's give, and
  under the finer contact the approach stalled short of the seat on still wires
  (docs/loop.md "The hanging robot").
- **The clamp is self-locking**: a line robot's gripper carries the robot once its other arm lets
  go, and holds it when the power fails, so its jaw is driven through a worm or a lead screw that
  the load cannot back-drive (a worm whose lead angle is below its friction angle).  The lever
  cannot be pushed open past where the drive holds it: the hinge's lower limit follows the lever
  while it closes and the drive's target while it opens (:meth:`HangingRobot.lock_clamp`), as
  stiff as the wire's contacts.  The drive squeezes the wire with the hanging robot's weight at
  the roller (``clamp_squeeze_nm``, 15.2 N m on the 45 mm lever: the arm that grasps must be
  able to carry the robot), the still world's servo scaled to it (the same closing speed).
  The still world's clamp is the plain 3 N m servo: nothing loads it there (docs/world.md).
- **The IMU** on the chassis (:class:`Imu`): a MEMS gyro and accelerometer with the noise
  densities of the InvenSense MPU-6050's datasheet (0.005 deg/s/sqrt(Hz), 400 ug/sqrt(Hz))
  over a 10 Hz bandwidth, roll and pitch from an attitude filter with 0.1 deg of noise.

Every random draw comes from the env's ``np_random`` at reset (in a fixed order after the
still world's, so a seed gives the same scene and start in both dynamics) or from a
generator seeded by one of those draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .line import GW_DIAMETER_MM
from .scene import ARM_PREFIX, WIRE_HEIGHT_M

__all__ = [
    "COM_BELOW_WIRE_M",
    "GW_MASS_KG_PER_M",
    "IMU_LOW",
    "IMU_NAMES",
    "ROBOT_MASS_KG",
    "WORK_WIND_LIMIT_MPS",
    "HangingRobot",
    "Imu",
    "Wind",
    "pendulum_estimate",
    "draw_still_motion",
    "draw_wind",
    "still_wire_sweep",
    "wire_speed_mps",
]

G = 9.81
ROBOT_MASS_KG = 30.0
COM_BELOW_WIRE_M = 0.25
ROBOT_BOX_M = (0.44, 0.20, 0.40)  # along the wire, across it, vertical
ROLL_DAMPING_RATIO = 0.05
PITCH_DAMPING_RATIO = 0.05
WHEEL_HALF_BASE_M = 0.15  # sim.scene's chassis wheels, 0.15 m either side
GW_MASS_KG_PER_M = 0.7
WORK_WIND_LIMIT_MPS = 10.7
WIRE_HEIGHT_ABOVE_GROUND_M = 40.0
TURBULENCE_I_REF = 0.16
STROUHAL = 0.185
AEOLIAN_WIND_MPS = (1.0, 7.0)
FINE_DIVISION = 4  # the physics step is divided by this while the clamp is at work ...
CLAMP_OFF_STOP_RAD = 0.02  # ... that is, this far off its open stop
IMU_GYRO_DENSITY = math.radians(0.005)  # rad/s per sqrt(Hz)
IMU_ACCEL_DENSITY = 400e-6 * G  # m/s^2 per sqrt(Hz)
IMU_BANDWIDTH_HZ = 10.0
IMU_ATTITUDE_SIGMA = math.radians(0.1)
# The MPU-6050's smallest full-scale ranges: +-250 deg/s, +-2 g; the readings saturate there.
IMU_GYRO_RANGE = math.radians(250.0)
IMU_ACCEL_RANGE = 2 * G
IMU_LOW = np.array([-math.pi, -math.pi / 2] + [-IMU_GYRO_RANGE] * 3 + [-IMU_ACCEL_RANGE] * 3,
                   np.float32)
# A still frame of the hanging robot (draw_still_motion): the chassis's swing as measured in
# the env (docs/world.md "The swing, measured": the period 1.20 s, the pendulum's estimate 1.19;
# after the arm lets go in calm air 0.33 to 2.95 deg, half peak to peak).
SWING_PERIOD_S = 1.20
SWING_AMPLITUDE_DEG = 3.0
IMU_NAMES = ("roll_rad", "pitch_rad", "gyro_x_radps", "gyro_y_radps", "gyro_z_radps",
             "accel_x_mps2", "accel_y_mps2", "accel_z_mps2")


def box_inertia(mass: float, size: tuple[float, float, float]) -> np.ndarray:
    """Principal moments of a uniform box (kg m^2)."""
    a, b, c = size
    return mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


def pendulum_estimate(mass_kg: float, com_below_m: float, inertia_com: float) -> dict:
    """The small-swing period (s) of a body hanging ``com_below_m`` under its pivot, its
    inertia about the pivot and its gravity stiffness m g h."""
    i_pivot = inertia_com + mass_kg * com_below_m ** 2
    k = mass_kg * G * com_below_m
    return {"period_s": 2 * math.pi * math.sqrt(i_pivot / k), "inertia_pivot": i_pivot,
            "stiffness_nm_per_rad": k}


@dataclass
class Wind:
    """The wind at the robot: a mean speed and direction with gusts along it."""

    mean_mps: float
    direction_rad: float  # the direction the wind blows towards, from the wire's axis (x)
    gust_seed: int
    gust_mps: float = 0.0

    def __post_init__(self) -> None:
        v = self.mean_mps
        self.sigma_mps = TURBULENCE_I_REF * (0.75 * v + 5.6) if v > 0 else 0.0
        length = 8.1 * 0.7 * WIRE_HEIGHT_ABOVE_GROUND_M
        self.time_scale_s = length / v if v > 0 else math.inf
        self._rng = np.random.default_rng(self.gust_seed)
        self.gust_mps = float(self._rng.normal(0.0, self.sigma_mps)) if v > 0 else 0.0

    def advance(self, dt: float) -> None:
        """The gust ``dt`` seconds on (exact discretisation of the OU process)."""
        if self.sigma_mps == 0.0:
            return
        a = math.exp(-dt / self.time_scale_s)
        self.gust_mps = float(a * self.gust_mps
                              + self.sigma_mps * math.sqrt(1 - a * a) * self._rng.normal())

    @property
    def speed_mps(self) -> float:
        return max(0.0, self.mean_mps + self.gust_mps)

    def vector(self) -> np.ndarray:
        s = self.speed_mps
        return np.array([s * math.cos(self.direction_rad), s * math.sin(self.direction_rad), 0])

    @property
    def cross_mps(self) -> float:
        """The mean wind's component across the wire."""
        return abs(self.mean_mps * math.sin(self.direction_rad))


@dataclass
class Vibration:
    """The wire's aeolian vibration at the grasp point, free of the arm: ``amplitude_m
    sin(2 pi f t + phase)``, vertical."""

    frequency_hz: float
    amplitude_m: float
    phase_rad: float
    loop_m: float
    antinode_m: float


def aeolian(wind: Wind, gw_catenary_m: float, node_distance_m: float, fraction: float,
            phase_rad: float) -> Vibration:
    """The vibration the mean wind across the wire sets up (see the module docstring)."""
    d = GW_DIAMETER_MM / 1000.0
    v = wind.cross_mps
    if not AEOLIAN_WIND_MPS[0] <= v <= AEOLIAN_WIND_MPS[1]:
        return Vibration(0.0, 0.0, 0.0, math.inf, 0.0)
    f = STROUHAL * v / d
    loop = math.sqrt(G * gw_catenary_m) / (2 * f)
    antinode = fraction * d / 2  # one diameter peak to peak at most
    amp = antinode * abs(math.sin(math.pi * node_distance_m / loop))
    return Vibration(f, amp, phase_rad, loop, antinode)


def draw_wind(rng: np.random.Generator) -> tuple[Wind, float, float]:
    """A wind and its vibration's draws, the same for an episode and a still frame: the
    wind (mean uniform from calm to :data:`WORK_WIND_LIMIT_MPS`, direction uniform, its gusts'
    seed), then the vibration's share of its largest antinode and its phase (rad)."""
    wind = Wind(float(rng.uniform(0.0, WORK_WIND_LIMIT_MPS)),
                float(rng.uniform(0.0, 2 * math.pi)), int(rng.integers(2**31)))
    return wind, float(rng.uniform(0.0, 1.0)), float(rng.uniform(0.0, 2 * math.pi))


class Imu:
    """The chassis's IMU: attitude (roll, pitch), gyro and accelerometer, with noise from a
    generator of the episode's noise seed and the frame (no draw of the env's ``np_random``)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        sid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, n)  # noqa: E731
        adr = lambda n: int(model.sensor_adr[sid(n)])  # noqa: E731
        self._gyro, self._accel, self._quat = adr("imu_gyro"), adr("imu_accel"), adr("imu_quat")

    def read(self, data: mujoco.MjData, noise_seed: int, frame: int) -> np.ndarray:
        s = data.sensordata
        q = s[self._quat:self._quat + 4]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, q)
        R = R.reshape(3, 3)
        roll = math.atan2(R[2, 1], R[2, 2])
        pitch = math.asin(float(np.clip(-R[2, 0], -1, 1)))
        rng = np.random.default_rng([noise_seed, frame, 0x1A0])
        bw = math.sqrt(IMU_BANDWIDTH_HZ)
        att = np.array([roll, pitch]) + rng.normal(0, IMU_ATTITUDE_SIGMA, 2)
        gyro = s[self._gyro:self._gyro + 3] + rng.normal(0, IMU_GYRO_DENSITY * bw, 3)
        acc = s[self._accel:self._accel + 3] + rng.normal(0, IMU_ACCEL_DENSITY * bw, 3)
        out = np.concatenate([att, gyro, acc]).astype(np.float32)
        return np.clip(out, IMU_LOW, -IMU_LOW)


class HangingRobot:
    """The carrier's physics for one episode: the wind (:meth:`draw`, :meth:`advance_wind`),
    the carrier's inertial and hinges (:meth:`apply`) and the wire's drive (:meth:`drive`)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        j = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        self.roll_joint, self.pitch_joint = j("carrier_roll"), j("carrier_pitch")
        self.roll_qadr = int(model.jnt_qposadr[self.roll_joint])
        self.pitch_qadr = int(model.jnt_qposadr[self.pitch_joint])
        self.carrier = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "carrier")
        self.imu_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "imu")
        self.imu = Imu(model)
        self.wire_joint = j("wire_z")
        self.wire_qadr = int(model.jnt_qposadr[self.wire_joint])
        self.wire_dof = int(model.jnt_dofadr[self.wire_joint])
        self.wire_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "wire")
        self.wire_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wire_collision")
        self._coarse_step_s = float(model.opt.timestep)
        self._stiff_wire_contacts()
        self._self_locking_clamp()
        self.division = 1  # the coarse step over the physics step now
        self._drive_n = 0.0
        self.wind: Wind | None = None
        self.vibration: Vibration | None = None
        self.wheels_x_m = 0.0

    def _stiff_wire_contacts(self) -> None:
        """The wire's contacts with a time constant of two physics steps (module docstring)."""
        m = self.model
        m.geom_solref[self.wire_geom] = [2 * m.opt.timestep, 1.0]
        m.geom_priority[self.wire_geom] = int(m.geom_priority.max()) + 1

    def resolve(self, fine: bool) -> int:
        """The physics step for the next control step (module docstring): the coarse step
        divided by :data:`FINE_DIVISION` when ``fine`` (the clamp at work), else the coarse
        step, the wire's and the clamp's contacts at two steps either way.  Returns how many
        physics steps make one coarse step."""
        k = FINE_DIVISION if fine else 1
        if k != self.division:
            m = self.model
            m.opt.timestep = self._coarse_step_s / k
            m.geom_solref[self.wire_geom, 0] = 2 * m.opt.timestep
            m.jnt_solref[self.clamp_joint, 0] = 2 * m.opt.timestep
            self.division = k
        return k

    def clamp_at_work(self, data: mujoco.MjData) -> bool:
        """The clamp off its open stop (closing, shut on the wire or opening): the physics step
        is the fine one then (module docstring)."""
        return float(data.qpos[self.clamp_qadr]) > self._clamp_open_rad + CLAMP_OFF_STOP_RAD

    def _self_locking_clamp(self) -> None:
        """The clamp's worm (module docstring): the drive scaled to squeeze with the hanging
        robot's weight at the roller, the hinge's lower limit as stiff as the wire's contacts
        (it is moved to where the drive holds the lever at every physics step, :meth:`drive`)."""
        m = self.model
        name = ARM_PREFIX + "clamp"
        self.clamp_joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        self.clamp_qadr = int(m.jnt_qposadr[self.clamp_joint])
        self.clamp_actuator = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        self._clamp_open_rad = float(m.jnt_range[self.clamp_joint, 0])
        roller = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, ARM_PREFIX + "clamp_jaw_roller")
        weight_n = self._hanging_mass_kg() * G
        self.clamp_squeeze_nm = weight_n * float(np.linalg.norm(m.geom_pos[roller]))
        a = self.clamp_actuator
        scale = self.clamp_squeeze_nm / float(m.actuator_forcerange[a, 1])
        m.actuator_forcerange[a] *= scale
        m.actuator_gainprm[a, 0] *= scale
        m.actuator_biasprm[a, 1] *= scale
        m.jnt_solref[self.clamp_joint] = [2 * m.opt.timestep, 1.0]
        m.jnt_solimp[self.clamp_joint] = [0.9999, 0.9999, 0.001, 0.5, 2.0]

    def _hanging_mass_kg(self) -> float:
        """The whole robot's mass: the carrier's own (:data:`ROBOT_MASS_KG`) and every body
        that hangs from it (the arm's links)."""
        m = self.model
        below = (m.body_rootid == self.carrier) & (np.arange(m.nbody) != self.carrier)
        return ROBOT_MASS_KG + float(m.body_mass[below].sum())

    def lock_clamp(self, data: mujoco.MjData) -> None:
        """The worm for the next physics step: the lever may close (the drive turns the worm)
        and open as far as the drive's target, but the load cannot open it further."""
        r = self.model.jnt_range[self.clamp_joint]
        held = max(float(r[0]), float(data.qpos[self.clamp_qadr]))
        r[0] = max(self._clamp_open_rad, min(held, float(data.ctrl[self.clamp_actuator])))

    def draw(self, rng: np.random.Generator, wind_mps: float | None, gw_catenary_m: float,
             node_distance_m: float, direction_deg: float | None = None) -> dict:
        """The episode's wind and vibration, drawn from ``rng`` (always the same number of
        draws: a given ``wind_mps`` or ``direction_deg`` changes no other draw)."""
        drawn, fraction, phase = draw_wind(rng)
        direction = drawn.direction_rad if direction_deg is None else \
            math.radians(float(direction_deg))
        mean = drawn.mean_mps if wind_mps is None else float(wind_mps)
        self.wind = Wind(mean, direction, drawn.gust_seed)
        self.model.opt.wind[:] = self.wind.vector()
        self.vibration = aeolian(self.wind, gw_catenary_m, node_distance_m, fraction, phase)
        v = self.vibration
        return {"wind_mps": mean, "wind_direction_deg": math.degrees(direction),
                "wind_cross_mps": self.wind.cross_mps,
                "gust_sigma_mps": self.wind.sigma_mps,
                "vibration_hz": v.frequency_hz, "vibration_amplitude_mm": 1000 * v.amplitude_m,
                "vibration_loop_m": v.loop_m if math.isfinite(v.loop_m) else 0.0}

    def apply(self, wheels_x_m: float, gw_catenary_m: float, node_distance_m: float) -> dict:
        """The robot's inertial, centred under its wheels at ``wheels_x_m``, and its hinges
        there with their stiffness and damping; the wire's slide at the grasp point,
        ``node_distance_m`` from the obstacle."""
        m = self.model
        self.wheels_x_m = wheels_x_m
        inertia = box_inertia(ROBOT_MASS_KG, ROBOT_BOX_M)
        m.body_mass[self.carrier] = ROBOT_MASS_KG
        m.body_ipos[self.carrier] = [wheels_x_m, 0.0, WIRE_HEIGHT_M - COM_BELOW_WIRE_M]
        m.body_iquat[self.carrier] = [1, 0, 0, 0]
        m.body_inertia[self.carrier] = inertia
        for jnt in (self.roll_joint, self.pitch_joint):
            m.jnt_pos[jnt] = [wheels_x_m, 0.0, WIRE_HEIGHT_M]
        m.site_pos[self.imu_site] = [wheels_x_m, 0.0, WIRE_HEIGHT_M - 0.1]
        roll = pendulum_estimate(ROBOT_MASS_KG, COM_BELOW_WIRE_M, inertia[0])
        pitch_i = inertia[1] + ROBOT_MASS_KG * COM_BELOW_WIRE_M ** 2
        tension = gw_catenary_m * GW_MASS_KG_PER_M * G
        k_pitch = 2 * WHEEL_HALF_BASE_M * tension
        m.jnt_stiffness[self.roll_joint] = 0.0
        m.jnt_stiffness[self.pitch_joint] = k_pitch
        roll_dof, pitch_dof = m.jnt_dofadr[self.roll_joint], m.jnt_dofadr[self.pitch_joint]
        m.dof_damping[roll_dof] = (2 * ROLL_DAMPING_RATIO
                                   * math.sqrt(roll["inertia_pivot"]
                                               * roll["stiffness_nm_per_rad"]))
        m.dof_damping[pitch_dof] = 2 * PITCH_DAMPING_RATIO * math.sqrt(pitch_i * k_pitch)
        # The wire at the grasp point (see the module docstring).
        m_l = GW_MASS_KG_PER_M
        mass = m_l * node_distance_m
        v = self.vibration
        omega = 2 * math.pi * v.frequency_hz
        k_wire = mass * omega ** 2 if v.amplitude_m > 0 else tension / node_distance_m
        c_wire = 2 * math.sqrt(tension * m_l)
        m.body_mass[self.wire_body] = mass
        m.jnt_range[self.clamp_joint, 0] = self._clamp_open_rad  # the worm: open at the start
        self.resolve(fine=False)
        m.jnt_stiffness[self.wire_joint] = k_wire
        m.dof_damping[self.wire_dof] = c_wire
        self._drive_n = c_wire * omega * v.amplitude_m
        return {"robot_mass_kg": ROBOT_MASS_KG, "wire_tension_n": tension,
                "wire_stiffness_n_per_m": k_wire, "wire_damping_ns_per_m": c_wire,
                "wire_drive_n": self._drive_n,
                "pitch_stiffness_nm_per_rad": k_pitch,
                "chassis_roll_period_s": roll["period_s"]}

    def settle_wire(self, data: mujoco.MjData) -> None:
        """The wire at t = 0 in its steady vibration (the response a quarter period behind
        the drive), free of the arm."""
        v = self.vibration
        omega = 2 * math.pi * v.frequency_hz
        data.qpos[self.wire_qadr] = v.amplitude_m * math.sin(v.phase_rad - math.pi / 2)
        data.qvel[self.wire_dof] = v.amplitude_m * omega * math.cos(v.phase_rad - math.pi / 2)

    def advance_wind(self, dt: float) -> None:
        """The gust ``dt`` seconds on, and the model's wind with it."""
        self.wind.advance(dt)
        self.model.opt.wind[:] = self.wind.vector()

    def drive(self, data: mujoco.MjData, t: float) -> None:
        """The wind's drive on the wire for the physics step from ``t``, and the clamp's worm."""
        self.lock_clamp(data)
        v = self.vibration
        data.qfrc_applied[self.wire_dof] = self._drive_n * math.sin(
            2 * math.pi * v.frequency_hz * t + v.phase_rad)

    def wire_offset(self, data: mujoco.MjData) -> np.ndarray:
        """The wire's displacement from its rest at the grasp point (m, world frame)."""
        return np.array([0.0, 0.0, float(data.qpos[self.wire_qadr])])

    def pendulum(self, data: mujoco.MjData) -> dict:
        """The small-swing pendulum estimate of the whole hanging robot (the carrier and the
        arm as it stands, from ``data``'s kinematics): its inertia about the wire's axis (the
        mass matrix's roll entry), the gravity stiffness m g h of its centre of mass h below
        the wire, the period 2 pi sqrt(I / (m g h))."""
        m = self.model
        e = np.zeros(m.nv)
        e[m.jnt_dofadr[self.roll_joint]] = 1.0
        col = np.zeros(m.nv)
        mujoco.mj_mulM(m, data, col, e)
        inertia = float(col[m.jnt_dofadr[self.roll_joint]])
        mass = self._hanging_mass_kg()
        below = float(WIRE_HEIGHT_M - data.subtree_com[self.carrier][2])
        k = mass * G * below
        return {"roll_inertia_kgm2": inertia, "hanging_mass_kg": mass,
                "com_below_wire_m": below, "roll_stiffness_nm_per_rad": k,
                "roll_period_estimate_s": 2 * math.pi * math.sqrt(inertia / k)}

    def arm_mount_quat(self, data: mujoco.MjData, arm_base: int) -> tuple[float, ...]:
        """The arm's base's orientation on the chassis (the carrier's frame, whose roll and
        pitch the IMU reads), a unit quaternion (w, x, y, z): what the robot's own calibration
        of its arm's mounting knows."""
        R = data.xmat[self.carrier].reshape(3, 3).T @ data.xmat[arm_base].reshape(3, 3)
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, R.reshape(-1))
        return tuple(float(x) for x in q)

    def roll_deg(self, data: mujoco.MjData) -> float:
        return math.degrees(float(data.qpos[self.roll_qadr]))

    def pitch_deg(self, data: mujoco.MjData) -> float:
        return math.degrees(float(data.qpos[self.pitch_qadr]))


def draw_still_motion(rng: np.random.Generator, cfg) -> None:
    """One still frame's instant of the hanging robot, into ``cfg`` (a
    :class:`sim.config.FrameConfig`; its ``vibration_*``, ``wind_*`` and
    ``chassis_roll_rate_degps``), drawn from ``rng`` after every other draw of the frame.

    The wind as :meth:`HangingRobot.draw` draws it (uniform from calm to
    :data:`WORK_WIND_LIMIT_MPS`, its direction uniform), the aeolian vibration it sets up
    (:func:`aeolian`) at the look point, ``|obstacle_x_m|`` from the fitting beside it (a
    node), or, with no fitting in view, anywhere along a loop; the vibration's phase now, and
    the chassis's swing: an amplitude uniform up to :data:`SWING_AMPLITUDE_DEG` at a uniform
    phase of the measured period (its roll angle is the frame's ``chassis_roll_deg``, drawn
    with the still world's).
    """
    wind, fraction, phase = draw_wind(rng)
    along = float(rng.uniform(0.0, 1.0))
    swing = float(rng.uniform(0.0, SWING_AMPLITUDE_DEG))
    swing_phase = float(rng.uniform(0.0, 2 * math.pi))
    loop = aeolian(wind, cfg.gw_catenary_m, 0.0, 1.0, 0.0).loop_m
    node = abs(cfg.obstacle_x_m) if cfg.obstacle != "none" or not math.isfinite(loop) \
        else along * loop
    v = aeolian(wind, cfg.gw_catenary_m, node, fraction, phase)
    cfg.wind_mps = wind.mean_mps
    cfg.wind_direction_deg = math.degrees(wind.direction_rad)
    cfg.vibration_hz = v.frequency_hz
    cfg.vibration_amplitude_mm = 1000.0 * v.amplitude_m
    cfg.vibration_phase_deg = math.degrees(phase)
    cfg.chassis_roll_rate_degps = swing * 2 * math.pi / SWING_PERIOD_S * math.cos(swing_phase)


def wire_speed_mps(cfg) -> float:
    """A still frame's wire's upward speed now (m/s): ``2 pi f A cos(phi)``."""
    return (2 * math.pi * cfg.vibration_hz * cfg.vibration_amplitude_mm / 1000.0
            * math.cos(math.radians(cfg.vibration_phase_deg)))


def still_wire_sweep(cfg, exposure_s: float, samples: int = 33) -> tuple[float, float]:
    """Where the wire was during a still frame's exposure, relative to where it is at its end
    (m, vertical; lowest and highest): its vibration ``A sin(phi + 2 pi f t)`` over the
    exposure's ``t`` in [-exposure_s, 0]."""
    a = cfg.vibration_amplitude_mm / 1000.0
    if a == 0.0 or exposure_s <= 0.0:
        return 0.0, 0.0
    phi = math.radians(cfg.vibration_phase_deg)
    t = np.linspace(-exposure_s, 0.0, samples)
    z = a * np.sin(phi + 2 * math.pi * cfg.vibration_hz * t) - a * math.sin(phi)
    return float(z.min()), float(z.max())
