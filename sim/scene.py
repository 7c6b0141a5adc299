"""The MuJoCo scene: the arm, the stranded ground wire, obstacles, distractors, light.

Built with ``mujoco.MjSpec``: the arm comes from ``assets/robot/arm.xml`` (the same file Pinocchio
loads), everything else is made here.  One compiled model serves every frame of sets A and B and
every episode of the env: a :class:`~sim.config.FrameConfig` is *applied* to the model's fields
(light, materials, body poses, joint positions), never compiled in, so a frame costs no compile.

World layout: the ground wire along the world x axis through (0, 0, WIRE_HEIGHT_M); its
detailed stranded mesh spans 1 m around the point the camera looks at, and plain cylinders of the
same material continue it along its sag over the towers to the horizon.  Around it stands the
overhead line of :mod:`sim.line`: lattice towers of one of three families (one textured mesh per
family, :mod:`sim.towers`), with their insulator strings, the phase conductors sagging between
them (single or bundled, with spacers), the second earth wire, the suspension clamp under the
nearest tower's earth-wire peak and a Stockbridge damper either side of it, trees beside the
corridor (:mod:`sim.trees`), the ground far below with a grass-and-soil texture
(:mod:`sim.textures`), and the robot's chassis with its other arm on the wire.  The line's
structures hang from one body, the *line frame* (its origin the look point, turned about y by
the wire's slope there), so that the wire's tangent is the world x axis.  Bodies and geoms that
a frame does not use are parked far below the ground and out of the renderer's groups.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

import assets
from conventions import IMAGE_HEIGHT, IMAGE_WIDTH, R_MUJOCO_CV, Intrinsics

from .config import N_TOWER, N_TREE, FrameConfig
from .line import (
    EW_ASSEMBLY_M,
    FAMILIES,
    FAMILY_NAMES,
    ground_wire_drop_m,
    line_tilt_rad,
    string_length_m,
)
from .textures import bark_texture, foliage_texture, steel_texture, terrain_texture
from .towers import Mesh, tower_model
from .trees import N_BRANCH, N_CLUMP, SPECIES, tree_template
from .wire import WireGeometry, core_mesh, strand_mesh

__all__ = [
    "ARM_XML",
    "WIRE_HEIGHT_M",
    "DEFAULT_WIRE_VARIANTS",
    "SceneError",
    "WireScene",
]

ARM_XML = assets.path(assets.ROBOT_MJCF)
WIRE_HEIGHT_M = 10.0
WIRE_MESH_LENGTH_M = 1.0
HIDDEN_GROUP = 5  # geoms of parked bodies go here; the renderer shows groups 0-2
#: the geom groups a rangefinder's beam meets: all but the hidden one.  MuJoCo's own rangefinder
#: sensor casts against every group, so it read the lattices of the tower families not drawn
#: (world 1's fault); the readings cast their own beams with this mask instead.
RANGE_GROUPS = np.array([g != HIDDEN_GROUP for g in range(mujoco.mjNGROUP)], np.uint8)
PARK = np.array([0.0, 0.0, -500.0])
# Air at 20 C and sea level (ISO 2533 standard atmosphere, 1.204 kg/m3; dynamic viscosity
# 1.81e-5 Pa s): MuJoCo's fluid forces in a hanging world.
AIR_DENSITY_KG_M3 = 1.204
AIR_VISCOSITY_PA_S = 1.81e-5
RING = 6  # vertices around each strand
WIRE_TEX_W, WIRE_TEX_H = 512, 144  # u along the wire, v around the strands
ARM_PREFIX = "arm/"
CAMERA_NAME = ARM_PREFIX + "hand_eye"
REACH_M = 300.0  # the farthest the camera draws: vis.map.zfar x stat.extent
N_FAR = 10  # segments of the far wire on either side
N_NODE = 15  # nodes of a sagging conductor's polyline across the reach
N_PHASE = 6
N_SUB = 4
N_SPACER = 4  # spacers drawn per phase, the nearest to the look point
GROUND_HALF_M = 400.0
GROUND_TEX_TILE_M = 40.0  # one tile of the terrain texture (512 texels: 8 cm a texel)
GROUND_GRID_M = 25.0  # the plane is drawn as quads this size (lit per vertex: a flat plane)
# Insulator colours: porcelain brown, porcelain white, toughened glass (blue-green); silicone
# housings grey or red-brown.
DISC_RGBA = ([0.42, 0.22, 0.12, 1], [0.82, 0.82, 0.80, 1], [0.40, 0.58, 0.55, 1])
COMPOSITE_RGBA = ([0.55, 0.56, 0.57, 1], [0.52, 0.30, 0.24, 1])

# (strands, lay ratio): strand diameters 2.4 to 3.3 mm at 16 mm, lay angles 11 to 17 degrees.
DEFAULT_WIRE_VARIANTS = (
    WireGeometry(n_strands=12, lay_ratio=12.0),
    WireGeometry(n_strands=14, lay_ratio=10.5),
    WireGeometry(n_strands=16, lay_ratio=14.0),
    WireGeometry(n_strands=18, lay_ratio=11.0, handedness=-1),
)


def camera_fovy_deg(arm_xml: Path = ARM_XML) -> float:
    """The hand-eye camera's vertical field of view, read from the robot's MJCF."""
    try:
        for cam in ET.parse(arm_xml).getroot().iter("camera"):
            if cam.get("name") == "hand_eye":
                return float(cam.get("fovy", "45"))
    except (OSError, ET.ParseError) as exc:
        raise SceneError(f"robot model {arm_xml} cannot be read: {exc}") from exc
    raise SceneError(f"robot model {arm_xml} has no camera named 'hand_eye'")


def rangefinder_geometry(arm_xml: Path = ARM_XML) -> dict:
    """The gripper's rangefinders in the hand-eye camera's CV frame (x right, y down, z ahead).

    ``{"names": [...], "origins_m": [[x, y, z], ...], "directions": [[dx, dy, dz], ...]}``:
    beam k starts at origin k and runs along direction k (the site's +z, as MuJoCo measures).
    They are rigid on the gripper, so this holds for every posture.
    """
    try:
        m = mujoco.MjModel.from_xml_path(str(arm_xml))
    except ValueError as exc:
        raise SceneError(f"robot model {arm_xml} does not load: {exc}") from exc
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_camlight(m, d)
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "hand_eye")
    R_wc = d.cam_xmat[cam].reshape(3, 3) @ R_MUJOCO_CV
    p_wc = d.cam_xpos[cam]
    names, origins, dirs = [], [], []
    for i in range(m.nsensor):
        if m.sensor_type[i] != mujoco.mjtSensor.mjSENS_RANGEFINDER:
            continue
        site = m.sensor_objid[i]
        names.append(m.sensor(i).name)
        origins.append((R_wc.T @ (d.site_xpos[site] - p_wc)).round(9).tolist())
        dirs.append((R_wc.T @ d.site_xmat[site].reshape(3, 3)[:, 2]).round(9).tolist())
    return {"names": names, "origins_m": origins, "directions": dirs}


class SceneError(ValueError):
    """The scene cannot be built (a missing or broken asset); the message says what to do."""


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _rot_z(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rot_x(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _quat_z_to(d: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions turning +z onto the directions ``d`` (N, 3)."""
    z = d / np.linalg.norm(d, axis=1, keepdims=True)
    q = np.stack([1.0 + z[:, 2], -z[:, 1], z[:, 0], np.zeros(len(z))], axis=1)
    n = np.linalg.norm(q, axis=1)
    q[n < 1e-9] = [0.0, 1.0, 0.0, 0.0]  # pointing straight down
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _level_nodes(base: np.ndarray, towers: list[float]) -> np.ndarray:
    """``base`` x nodes (sorted) with the nearest interior node moved onto each tower within
    them, so that a polyline bends exactly where the wire passes over a tower."""
    x = base.copy()
    free = np.ones(len(x), bool)
    free[[0, -1]] = False
    for t in towers:
        if x[0] < t < x[-1]:
            k = int(np.argmin(np.where(free, np.abs(x - t), np.inf)))
            x[k], free[k] = t, False
    return np.sort(x)


# Nodes of the conductors' polylines along the line frame's x: dense near the look point.
_NODES = np.r_[-np.array([300, 190, 120, 72, 40, 20, 8.0]), 0.0,
               np.array([8, 20, 40, 72, 120, 190, 300.0])]
assert len(_NODES) == N_NODE


@dataclass(frozen=True)
class SceneOptions:
    width: int = IMAGE_WIDTH
    height: int = IMAGE_HEIGHT
    shadow_size: int = 1024
    wire_variants: tuple[WireGeometry, ...] = DEFAULT_WIRE_VARIANTS
    arm_xml: Path = ARM_XML
    #: the robot hangs on the wire (:mod:`sim.hanging`): the arm's base and the chassis sit
    #: on a carrier that rolls about the wire and pitches at its wheels, the air has its
    #: density and viscosity (MuJoCo's fluid forces), an IMU sits on the carrier, and the
    #: wire can move (its aeolian vibration).  False: the still world of sets A and B, the
    #: arm's base welded to the world.
    hanging: bool = False


class WireScene:
    """The compiled scene with named readers.  Not thread-safe; one per process."""

    def __init__(self, options: SceneOptions | None = None) -> None:
        self.options = options or SceneOptions()
        self.spec = self._build_spec()
        try:
            self.model = self.spec.compile()
        except ValueError as exc:
            raise SceneError(f"the scene does not compile: {exc}") from exc
        self.data = mujoco.MjData(self.model)
        self._index()

    # ------------------------------------------------------------------ building
    def _build_spec(self) -> mujoco.MjSpec:
        o = self.options
        if not Path(o.arm_xml).is_file():
            raise SceneError(f"robot model {o.arm_xml} is missing; reinstall wiregrasp (the "
                             "package ships assets/robot/arm.xml)")
        diameters = {g.diameter_m for g in o.wire_variants}
        if len(diameters) != 1:
            raise SceneError(f"wire variants of different diameters ({sorted(diameters)} m) are "
                             "not supported: one scene has one wire (its collision capsule, "
                             "far spans and labels use one radius); give every variant the same "
                             "diameter_m")
        spec = mujoco.MjSpec()
        spec.modelname = "wiregrasp_scene"
        spec.compiler.degree = False
        spec.option.timestep = 0.002
        spec.stat.extent = 2.0
        spec.stat.center = [0, 0, WIRE_HEIGHT_M]
        vis = spec.visual
        vis.global_.offwidth = max(o.width, 640)
        vis.global_.offheight = max(o.height, 480)
        vis.quality.shadowsize = o.shadow_size
        vis.quality.offsamples = 0  # the sensor model's blur does the anti-aliasing
        vis.quality.numslices = 12
        vis.quality.numstacks = 6
        vis.map.znear = 0.004  # x extent: 8 mm
        vis.map.zfar = 150.0  # x extent: 300 m
        vis.map.shadowclip = 0.6
        vis.headlight.ambient = [0, 0, 0]
        vis.headlight.diffuse = [0, 0, 0]
        vis.headlight.specular = [0, 0, 0]

        self._add_materials(spec)
        wb = spec.worldbody
        sun = wb.add_light(name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        sun.castshadow = True
        sun.pos = [0, 0, WIRE_HEIGHT_M + 3]
        sun.dir = [0, 0, -1]
        fill = wb.add_light(name="skyfill", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        fill.castshadow = False
        fill.pos = [0, 0, WIRE_HEIGHT_M + 3]
        fill.dir = [0, 0, -1]

        self._add_wire(spec)
        self._add_obstacles(spec)
        self._add_line(spec)
        robot = self._add_carrier(spec) if o.hanging else wb
        self._add_chassis(robot)

        try:
            arm = mujoco.MjSpec.from_file(str(o.arm_xml))
        except ValueError as exc:
            raise SceneError(f"robot model {o.arm_xml} does not load: {exc}") from exc
        frame = robot.add_frame()
        frame.attach_body(arm.body("arm_base"), ARM_PREFIX, "")
        if o.hanging:  # the moving wire touches only the arm (its fittings ride with it)
            for body in spec.bodies:
                if body.name and body.name != "wire" and not body.name.startswith(ARM_PREFIX):
                    spec.add_exclude(bodyname1="wire", bodyname2=body.name)
        return spec

    @staticmethod
    def _add_carrier(spec: mujoco.MjSpec):
        """The hanging robot's carrier (:mod:`sim.hanging`): a body at the world's origin
        (so that its children's positions are world positions at rest) whose two hinges
        pass through the wire's axis at the wheels: ``carrier_roll`` about the wire,
        ``carrier_pitch`` across it.  Its inertial (the robot's mass, its centre below the
        wheels) and the hinges' place along the wire, stiffness and damping are set per
        episode (``sim.hanging.HangingRobot.apply``); the chassis and the arm's base are its
        children.  The air's density and viscosity switch on MuJoCo's fluid forces (the
        inertia-box model) for every moving body; ``model.opt.wind`` is the wind."""
        spec.option.density = AIR_DENSITY_KG_M3
        spec.option.viscosity = AIR_VISCOSITY_PA_S
        c = spec.worldbody.add_body(name="carrier", pos=[0, 0, 0])
        c.explicitinertial = True
        c.mass = 30.0
        c.ipos = [0, 0, WIRE_HEIGHT_M - 0.25]
        c.inertia = [0.1, 0.1, 0.1]
        for name, axis in (("carrier_roll", [1, 0, 0]), ("carrier_pitch", [0, 1, 0])):
            c.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis,
                        pos=[0, 0, WIRE_HEIGHT_M])
        c.add_site(name="imu", pos=[0, 0, WIRE_HEIGHT_M - 0.1], group=4)
        for kind, name in ((mujoco.mjtSensor.mjSENS_GYRO, "imu_gyro"),
                           (mujoco.mjtSensor.mjSENS_ACCELEROMETER, "imu_accel"),
                           (mujoco.mjtSensor.mjSENS_FRAMEQUAT, "imu_quat")):
            spec.add_sensor(name=name, type=kind, objname="imu",
                            objtype=mujoco.mjtObj.mjOBJ_SITE)
        return c

    @staticmethod
    def _image_texture(spec: mujoco.MjSpec, name: str, rgb: np.ndarray) -> None:
        tex = spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D,
                               width=rgb.shape[1], height=rgb.shape[0], nchannel=3)
        tex.data = np.ascontiguousarray(rgb, np.uint8).tobytes()

    def _add_materials(self, spec: mujoco.MjSpec) -> None:
        self._image_texture(spec, "ground_tex", terrain_texture())
        rep = 2 * GROUND_HALF_M / GROUND_TEX_TILE_M
        # grass and soil are matte: a small, broad specular term
        ground = spec.add_material(name="ground_mat", texrepeat=[rep, rep], specular=0.05,
                                   shininess=0.1)
        ground.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "ground_tex"
        tex = spec.add_texture(
            name="wire_tex", type=mujoco.mjtTexture.mjTEXTURE_2D, width=WIRE_TEX_W,
            height=WIRE_TEX_H, nchannel=3,
        )
        tex.data = np.full(WIRE_TEX_W * WIRE_TEX_H * 3, 160, dtype=np.uint8).tobytes()
        wire = spec.add_material(name="wire_mat", rgba=[1, 1, 1, 1])
        wire.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "wire_tex"
        spec.add_material(name="wire_core_mat", rgba=[0.05, 0.05, 0.05, 1])
        spec.add_material(name="wire_far_mat", rgba=[0.5, 0.5, 0.5, 1])
        spec.add_material(name="galvanised", rgba=[0.55, 0.57, 0.58, 1], specular=0.4,
                          shininess=0.3)
        spec.add_material(name="cast_iron", rgba=[0.25, 0.25, 0.26, 1], specular=0.2)
        steel = steel_texture()
        self._steel_tex_mean = float(steel.mean()) / 255.0
        self._image_texture(spec, "steel_tex", steel)
        tower = spec.add_material(name="tower_mat", rgba=[1, 1, 1, 1], specular=0.15,
                                  shininess=0.2)
        tower.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "steel_tex"
        spec.add_material(name="hardware_mat", rgba=[0.5, 0.5, 0.5, 1], specular=0.3,
                          shininess=0.3)
        spec.add_material(name="disc_mat", rgba=DISC_RGBA[0], specular=0.5, shininess=0.6)
        spec.add_material(name="composite_mat", rgba=COMPOSITE_RGBA[0], specular=0.15,
                          shininess=0.2)
        spec.add_material(name="conductor_mat", rgba=[0.6, 0.6, 0.62, 1], specular=0.5)
        self._image_texture(spec, "bark_tex", bark_texture())
        bark = spec.add_material(name="bark", texrepeat=[2, 6])
        bark.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "bark_tex"
        self._image_texture(spec, "leaf_tex", foliage_texture())
        leaves = spec.add_material(name="leaves", texrepeat=[3, 3])
        leaves.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "leaf_tex"
        spec.add_material(name="chassis_mat", rgba=[0.85, 0.55, 0.1, 1], specular=0.3)
        spec.add_material(name="robot_dark", rgba=[0.12, 0.12, 0.13, 1], specular=0.3)

    def _add_wire(self, spec: mujoco.MjSpec) -> None:
        wb = spec.worldbody
        self._wire_variant_bodies = []
        for k, g in enumerate(self.options.wire_variants):
            v, n, uv, f = strand_mesh(g, WIRE_MESH_LENGTH_M, samples_per_lay=24, ring=RING)
            mesh = spec.add_mesh(name=f"wire_strands_{k}")
            mesh.uservert = v.ravel().tolist()
            mesh.usernormal = n.ravel().tolist()
            mesh.usertexcoord = uv.ravel().tolist()
            mesh.userface = f.ravel().tolist()
            cv, cf = core_mesh(g.helix_radius_m, WIRE_MESH_LENGTH_M)
            core = spec.add_mesh(name=f"wire_core_{k}")
            core.uservert = cv.ravel().tolist()
            core.userface = cf.ravel().tolist()
            body = wb.add_body(name=f"wire_variant_{k}", pos=PARK.tolist())
            body.add_geom(name=f"wire_strands_{k}", type=mujoco.mjtGeom.mjGEOM_MESH,
                          meshname=f"wire_strands_{k}", material="wire_mat", contype=0,
                          conaffinity=0, group=1)
            body.add_geom(name=f"wire_core_{k}", type=mujoco.mjtGeom.mjGEOM_MESH,
                          meshname=f"wire_core_{k}", material="wire_core_mat", contype=0,
                          conaffinity=0, group=1)
            self._wire_variant_bodies.append(f"wire_variant_{k}")
        wire = wb.add_body(name="wire", pos=[0, 0, WIRE_HEIGHT_M])
        if self.options.hanging:
            # The wire at the grasp point moves up and down (its aeolian vibration and its
            # give under the arm): a slide whose mass, stiffness, damping and drive are set
            # per episode (sim.hanging); gravity is the span's and is in its rest position.
            wire.add_joint(name="wire_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
            wire.explicitinertial = True
            wire.mass, wire.inertia, wire.ipos = 0.4, [1e-3, 1e-3, 1e-3], [0, 0, 0]
            wire.gravcomp = 1.0
        half = WIRE_MESH_LENGTH_M / 2
        r = self.options.wire_variants[0].diameter_m / 2
        # The far wire: on either side a polyline along the wire's sag, from the mesh's end
        # over the towers to the reach (placed per frame, apply_world).
        for side, sgn in (("pos", 1), ("neg", -1)):
            for k in range(N_FAR):
                wire.add_geom(
                    name=f"wire_far_{side}_{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    fromto=[sgn * (half - 0.002 + k), 0, 0, sgn * (half + k + 1.0), 0, 0],
                    size=[r * 0.97, 0, 0], material="wire_far_mat", contype=0,
                    conaffinity=0, group=1,
                )
        # The plain capsule the physics sees.
        wire.add_geom(
            name="wire_collision", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[-3.0, 0, 0, 3.0, 0, 0], size=[r, 0, 0], group=3, rgba=[0, 1, 0, 0.3],
            condim=3, friction=[1.0, 0.02, 0.001],
        )
        broken = wb.add_body(name="broken_strand", pos=PARK.tolist())
        rs = self.options.wire_variants[0].strand_radius_m
        broken.add_geom(name="broken_strand_a", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                        fromto=[0, 0, 0, 0.03, 0.004, -0.008], size=[rs, 0, 0],
                        material="wire_mat", contype=0, conaffinity=0, group=1)
        broken.add_geom(name="broken_strand_b", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                        fromto=[0.03, 0.004, -0.008, 0.07, 0.012, -0.03], size=[rs, 0, 0],
                        material="wire_mat", contype=0, conaffinity=0, group=1)

    def _add_obstacles(self, spec: mujoco.MjSpec) -> None:
        wb = spec.worldbody
        cap = mujoco.mjtGeom.mjGEOM_CAPSULE
        box = mujoco.mjtGeom.mjGEOM_BOX
        cyl = mujoco.mjtGeom.mjGEOM_CYLINDER
        # Stockbridge damper: a clamp on the wire, a 0.6 m messenger cable hanging 45 mm below
        # it, and a cast weight at each end.  One either side of the suspension clamp: the
        # obstacle's ("damper") and the one across the clamp ("damper_b").
        dampers = []
        for name in ("damper", "damper_b"):
            d = wb.add_body(name=name, pos=PARK.tolist())
            d.add_geom(name=f"{name}_clamp", type=box, size=[0.03, 0.014, 0.02],
                       pos=[0, 0, 0.0], material="galvanised")
            d.add_geom(name=f"{name}_neck", type=box, size=[0.01, 0.006, 0.02],
                       pos=[0, 0, -0.035], material="galvanised")
            d.add_geom(name=f"{name}_messenger", type=cap,
                       fromto=[-0.3, 0, -0.05, 0.3, 0, -0.05], size=[0.006, 0, 0],
                       material="galvanised")
            for s in (-1, 1):
                d.add_geom(name=f"{name}_weight_{'ab'[s > 0]}", type=cyl,
                           fromto=[s * 0.2, 0, -0.055, s * 0.34, 0, -0.055],
                           size=[0.033, 0, 0], material="cast_iron")
            dampers.append(d)
        # Suspension clamp: a saddle around the wire with two U-bolts and the hanging link plates
        # that carry it from the tower.
        c = wb.add_body(name="clamp", pos=PARK.tolist())
        c.add_geom(name="clamp_saddle", type=box, size=[0.08, 0.02, 0.016], pos=[0, 0, -0.006],
                   material="galvanised")
        for s in (-1, 1):
            c.add_geom(name=f"clamp_bolt_{'ab'[s > 0]}", type=box, size=[0.006, 0.022, 0.022],
                       pos=[s * 0.045, 0, 0.0], material="galvanised")
        c.add_geom(name="clamp_link", type=box, size=[0.012, 0.004, 0.18], pos=[0, 0.024, 0.17],
                   material="galvanised")
        c.add_geom(name="clamp_link_b", type=box, size=[0.012, 0.004, 0.18], pos=[0, -0.024, 0.17],
                   material="galvanised")
        for geom in [g for d in dampers for g in d.geoms] + list(c.geoms):
            geom.group = 1
            geom.condim = 3

    def _add_mesh(self, spec: mujoco.MjSpec, name: str, mesh: Mesh) -> None:
        m = spec.add_mesh(name=name)
        m.uservert = mesh.vert.ravel()
        m.usernormal = mesh.normal.ravel()
        m.usertexcoord = mesh.uv.ravel()
        m.userface = mesh.face.ravel().astype(np.int32)
        m.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL  # visual only; open prisms

    def _add_line(self, spec: mujoco.MjSpec) -> None:
        """The overhead line's structures, in one body (the line frame, placed per frame):
        the ground, the towers (a mesh per family, one instance body per tower within
        reach), the phase conductors, the other earth wire, spacers and yoke plates, trees."""
        wb = spec.worldbody
        cyl, box = mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_BOX
        vis = dict(contype=0, conaffinity=0)
        line = wb.add_body(name="line", pos=[0, 0, WIRE_HEIGHT_M])
        line.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                      size=[GROUND_HALF_M, GROUND_HALF_M, GROUND_GRID_M],
                      material="ground_mat", **vis)
        self.tower_models = {}
        for fam in FAMILY_NAMES:
            tm = tower_model(fam)
            self.tower_models[fam] = tm
            self._add_mesh(spec, f"lattice_{fam}", tm.lattice)
            for kind, (diel, metal) in tm.insulators.items():
                self._add_mesh(spec, f"{kind}_{fam}", diel)
                self._add_mesh(spec, f"{kind}_metal_{fam}", metal)
        for i in range(N_TOWER):
            t = line.add_body(name=f"tower_{i}", pos=PARK.tolist())
            for fam in FAMILY_NAMES:
                t.add_geom(name=f"tower_{i}_{fam}", type=mujoco.mjtGeom.mjGEOM_MESH,
                           meshname=f"lattice_{fam}", material="tower_mat", **vis)
                for kind, mat in (("disc", "disc_mat"), ("composite", "composite_mat")):
                    t.add_geom(name=f"tower_{i}_{fam}_{kind}", type=mujoco.mjtGeom.mjGEOM_MESH,
                               meshname=f"{kind}_{fam}", material=mat, **vis)
                    t.add_geom(name=f"tower_{i}_{fam}_{kind}_metal",
                               type=mujoco.mjtGeom.mjGEOM_MESH,
                               meshname=f"{kind}_metal_{fam}", material="hardware_mat", **vis)
        # Polylines placed per frame (unit cylinders to start with).
        unit = dict(type=cyl, fromto=[0, 0, -600, 0, 0, -599], size=[0.01, 0, 0], **vis)
        for p in range(N_PHASE):
            for s in range(N_SUB):
                for k in range(N_NODE - 1):
                    line.add_geom(name=f"phase_{p}_{s}_{k}", material="conductor_mat", **unit)
        for k in range(N_NODE - 1):
            line.add_geom(name=f"earthwire_{k}", material="wire_far_mat", **unit)
        for p in range(N_PHASE):
            for j in range(N_SPACER):
                for b in range(4):
                    line.add_geom(name=f"spacer_{p}_{j}_{b}", type=box, pos=[0, 0, -600],
                                  size=[0.2, 0.02, 0.012], material="hardware_mat", **vis)
        for i in range(N_TOWER):
            for p in range(N_PHASE):
                line.add_geom(name=f"yoke_{i}_{p}", type=box, pos=[0, 0, -600],
                              size=[0.008, 0.25, 0.05], material="hardware_mat", **vis)
        # Trees: a trunk, branches and foliage clumps each, shaped per frame by species.
        self.tree_templates = {sp: tree_template(sp) for sp in SPECIES}
        cap, ell = mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_ELLIPSOID
        for i in range(N_TREE):
            t = line.add_body(name=f"tree_{i}", pos=PARK.tolist())
            t.add_geom(name=f"tree_{i}_trunk", type=cap, size=[0.1, 1, 0], material="bark",
                       **vis)
            for k in range(N_BRANCH):
                t.add_geom(name=f"tree_{i}_branch_{k}", type=cap, size=[0.05, 0.5, 0],
                           material="bark", **vis)
            for k in range(N_CLUMP):
                t.add_geom(name=f"tree_{i}_clump_{k}", type=ell, size=[1, 1, 1],
                           material="leaves", **vis)

    def _add_chassis(self, parent) -> None:
        """The inspection robot's body hanging on the wire by two wheels (it casts shadows),
        and its other arm, holding the wire beyond the chassis: a column of two links (50 to
        60 mm tubes, the off-line arm's construction, assets/robot/README.md) from the
        chassis' far end up to a head over the wire, with the walking wheel on top of the
        wire, a pinch roller under it and the head's motor housing beside it."""
        b = parent.add_body(name="chassis", pos=PARK.tolist())
        if self.options.hanging:  # the carrier's inertial is the robot's: these weigh nothing
            b.explicitinertial = True
            b.mass, b.inertia, b.ipos = 1e-9, [1e-12, 1e-12, 1e-12], [0, 0, 0]
        vis = dict(contype=0, conaffinity=0)
        box, cyl = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER
        cap = mujoco.mjtGeom.mjGEOM_CAPSULE
        b.add_geom(name="chassis_box", type=box, size=[0.22, 0.07, 0.12],
                   pos=[0, 0.09, -0.2], material="chassis_mat", **vis)
        for s in (-1, 1):
            b.add_geom(name=f"chassis_wheel_{'ab'[s > 0]}", type=cyl,
                       pos=[s * 0.15, 0, 0.035], quat=[0.7071068, 0.7071068, 0, 0],
                       size=[0.045, 0.02, 0], material="cast_iron", **vis)
            b.add_geom(name=f"chassis_arm_{'ab'[s > 0]}", type=box,
                       pos=[s * 0.15, 0.05, -0.03], size=[0.015, 0.01, 0.09],
                       material="chassis_mat", **vis)
        # The other arm, built along +x (mirrored per frame to the side away from the look
        # point): base on the chassis' end, two links, the head on the wire.
        arm = [("base", cyl, dict(fromto=[0.2, 0.09, -0.08, 0.2, 0.09, -0.04],
                                   size=[0.05, 0, 0]), "robot_dark"),
               ("lower", cap, dict(fromto=[0.2, 0.09, -0.04, 0.3, 0.11, 0.10],
                                    size=[0.03, 0, 0]), "chassis_mat"),
               ("elbow", cyl, dict(fromto=[0.3, 0.075, 0.10, 0.3, 0.145, 0.10],
                                    size=[0.04, 0, 0]), "robot_dark"),
               ("upper", cap, dict(fromto=[0.3, 0.11, 0.10, 0.4, 0.07, 0.06],
                                    size=[0.025, 0, 0]), "chassis_mat"),
               ("head", box, dict(pos=[0.4, 0.055, 0.03], size=[0.06, 0.02, 0.05]),
                "chassis_mat"),
               ("motor", cyl, dict(fromto=[0.4, 0.075, 0.05, 0.4, 0.13, 0.05],
                                    size=[0.035, 0, 0]), "robot_dark"),
               ("wheel", cyl, dict(pos=[0.4, 0, 0.035], quat=[0.7071068, 0.7071068, 0, 0],
                                    size=[0.045, 0.02, 0]), "cast_iron"),
               ("roller", cyl, dict(pos=[0.4, 0, -0.03], quat=[0.7071068, 0.7071068, 0, 0],
                                     size=[0.02, 0.018, 0]), "cast_iron")]
        for name, kind, geo, mat in arm:
            b.add_geom(name=f"other_arm_{name}", type=kind, material=mat, **geo, **vis)

    # ------------------------------------------------------------------ indexing
    def _index(self) -> None:
        m = self.model
        name = mujoco.mj_name2id
        self.camera_id = name(m, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA_NAME)
        if self.camera_id < 0:
            raise SceneError(f"the robot model has no camera named {CAMERA_NAME!r}")
        self.arm_base_id = name(m, mujoco.mjtObj.mjOBJ_BODY, ARM_PREFIX + "arm_base")
        self.sun_id = name(m, mujoco.mjtObj.mjOBJ_LIGHT, "sun")
        self.fill_id = name(m, mujoco.mjtObj.mjOBJ_LIGHT, "skyfill")
        self.wire_tex_id = name(m, mujoco.mjtObj.mjOBJ_TEXTURE, "wire_tex")
        self.wire_mat_id = name(m, mujoco.mjtObj.mjOBJ_MATERIAL, "wire_mat")
        self.far_mat_id = name(m, mujoco.mjtObj.mjOBJ_MATERIAL, "wire_far_mat")
        self.ground_mat_id = name(m, mujoco.mjtObj.mjOBJ_MATERIAL, "ground_mat")
        body = lambda n: name(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
        self.variant_body_ids = [body(n) for n in self._wire_variant_bodies]
        self.wire_body_id = body("wire")
        self.parkable = {
            n: body(n)
            for n in ["damper", "damper_b", "clamp", "chassis", "broken_strand"]
            + [f"tower_{i}" for i in range(N_TOWER)]
            + [f"tree_{i}" for i in range(N_TREE)]
        }
        #: the wire's drawn pieces at the look point, which go where the wire goes (its
        #: stranded meshes, a broken strand); the wire's own body besides them
        self.wire_piece_ids = np.array([*self.variant_body_ids, self.parkable["broken_strand"]])
        self._geom_group0 = m.geom_group.copy()
        self._body_geoms = {
            b: np.flatnonzero(m.geom_bodyid == b)
            for b in list(self.parkable.values()) + self.variant_body_ids
        }
        geom_names = [m.geom(i).name for i in range(m.ngeom)]
        self.wire_geom_ids = np.array(
            [i for i, g in enumerate(geom_names)
             if g.startswith(("wire_strands_", "wire_core_", "wire_far_", "broken_strand"))],
            dtype=np.int32,
        )
        gid = lambda n: name(m, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
        mat = lambda n: name(m, mujoco.mjtObj.mjOBJ_MATERIAL, n)  # noqa: E731
        self.line_body_id = body("line")
        self.ground_id = gid("ground")
        self.far_geoms = np.array([[gid(f"wire_far_{side}_{k}") for k in range(N_FAR)]
                                   for side in ("pos", "neg")])
        self.phase_geoms = np.array([[[gid(f"phase_{p}_{s}_{k}") for k in range(N_NODE - 1)]
                                      for s in range(N_SUB)] for p in range(N_PHASE)])
        self.earthwire_geoms = np.array([gid(f"earthwire_{k}") for k in range(N_NODE - 1)])
        self.spacer_geoms = np.array([[[gid(f"spacer_{p}_{j}_{b}") for b in range(4)]
                                       for j in range(N_SPACER)] for p in range(N_PHASE)])
        self.yoke_geoms = np.array([[gid(f"yoke_{i}_{p}") for p in range(N_PHASE)]
                                    for i in range(N_TOWER)])
        self._dynamic_geoms = np.concatenate([self.phase_geoms.ravel(), self.earthwire_geoms,
                                              self.spacer_geoms.ravel(),
                                              self.yoke_geoms.ravel()])
        self.tower_geoms = {
            (i, fam): {part: gid(f"tower_{i}_{fam}{suffix}") for part, suffix in
                       (("lattice", ""), ("disc", "_disc"), ("disc_metal", "_disc_metal"),
                        ("composite", "_composite"),
                        ("composite_metal", "_composite_metal"))}
            for i in range(N_TOWER) for fam in FAMILY_NAMES}
        self.tree_geom_ids = np.array(
            [[gid(f"tree_{i}_trunk")] + [gid(f"tree_{i}_branch_{k}") for k in range(N_BRANCH)]
             + [gid(f"tree_{i}_clump_{k}") for k in range(N_CLUMP)] for i in range(N_TREE)])
        self.other_arm_geoms = np.array([i for i, g in enumerate(geom_names)
                                         if g.startswith("other_arm_")])
        pos0 = m.geom_pos[self.other_arm_geoms].copy()
        quat0 = m.geom_quat[self.other_arm_geoms].copy()
        mirrored = []
        for q in quat0:  # the same geom mirrored across the y-z plane (x -> -x)
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, q)
            axis = R.reshape(3, 3)[:, 2] * [-1, 1, 1]
            mirrored.append(_quat_z_to(axis[None])[0])
        self._other_arm_pose = {1: (pos0, quat0),
                                -1: (pos0 * [-1, 1, 1], np.array(mirrored))}
        self.mat_ids = {n: mat(n) for n in ("tower_mat", "disc_mat", "composite_mat",
                                            "conductor_mat", "hardware_mat", "leaves",
                                            "bark")}
        # Geoms placed per frame: MuJoCo skips the offset of a geom that sat on its body's
        # frame when compiled (geom_sameframe); these must always have theirs applied.
        moved = np.concatenate([[self.ground_id], self._dynamic_geoms, self.far_geoms.ravel(),
                                self.tree_geom_ids.ravel(), self.other_arm_geoms])
        m.geom_sameframe[moved] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
        # Arm joints: every hinge or slide joint of the robot model (the carrier's hinges of
        # a hanging robot are not the arm's); the joint type as an int, as a numpy integer is
        # not found among the enum's members.
        self.arm_joint_ids = [
            j for j in range(m.njnt)
            if int(m.jnt_type[j]) in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
            and m.joint(j).name.startswith(ARM_PREFIX)
        ]
        #: the wire's displacement from its rest (m, world frame): its aeolian vibration in a
        #: hanging world (the env moves the wire's bodies by it), zero in the still world
        self.wire_offset = np.zeros(3)
        self.arm_qpos_adr = np.array([m.jnt_qposadr[j] for j in self.arm_joint_ids])
        self.home_qpos = self._home_qpos()
        # Rangefinders: the central one along the approach axis, then the fan, by name.
        rf = [i for i in range(m.nsensor)
              if m.sensor_type[i] == mujoco.mjtSensor.mjSENS_RANGEFINDER]
        names = {i: m.sensor(i).name.removeprefix(ARM_PREFIX) for i in rf}
        self.range_sensor = next((i for i in rf if names[i] == "range"), None)
        self.fan_sensors = sorted((i for i in rf if names[i] != "range"), key=names.get)
        self.fan_names = [names[i] for i in self.fan_sensors]
        self._ray_geom = np.zeros(1, np.int32)  # mj_ray's hit geom (unused)
        self.intrinsics = Intrinsics(self.options.width, self.options.height,
                                     float(m.cam_fovy[self.camera_id]))
        self.wire_radius_m = self.options.wire_variants[0].diameter_m / 2
        # Pristine copies of everything apply() writes, so no frame leaks into the next.
        self._body_pos0 = m.body_pos.copy()
        self._body_quat0 = m.body_quat.copy()

    def _home_qpos(self) -> np.ndarray:
        m = self.model
        k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, ARM_PREFIX + "home")
        if k < 0:
            k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        if k >= 0:
            return m.key_qpos[k].copy()
        return m.qpos0.copy()

    # ------------------------------------------------------------------ readers
    def camera_pose_mujoco(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, 3x3 world-from-camera rotation) of the hand-eye camera, MuJoCo convention."""
        c = self.camera_id
        return self.data.cam_xpos[c].copy(), self.data.cam_xmat[c].reshape(3, 3).copy()

    def rangefinder_readings(self) -> tuple[float, np.ndarray]:
        """(central range, fan ranges in ``fan_names`` order) in metres; -1 where no hit.

        Each beam is cast as MuJoCo's rangefinder casts it (from its site along the site's z
        axis, its own body excluded), at the current kinematics, against the geoms that exist
        in the scene: not those of ``HIDDEN_GROUP``.
        """
        m, d = self.model, self.data

        def beam(sensor: int) -> float:
            site = m.sensor_objid[sensor]
            return float(mujoco.mj_ray(m, d, d.site_xpos[site], d.site_xmat[site][2::3],
                                       RANGE_GROUPS, 1, int(m.site_bodyid[site]), self._ray_geom))

        central = beam(self.range_sensor) if self.range_sensor is not None else -1.0
        return central, np.array([beam(i) for i in self.fan_sensors])

    def wire_axis_world(self) -> tuple[np.ndarray, np.ndarray]:
        """A point on the wire's axis and its unit direction, in world coordinates (the
        wire's rest axis moved by ``wire_offset``)."""
        return (np.array([0.0, 0.0, WIRE_HEIGHT_M]) + self.wire_offset,
                np.array([1.0, 0.0, 0.0]))

    def set_camera_pose(self, T_world_camera_mj: np.ndarray, qpos: np.ndarray) -> None:
        """Place the arm so that with joint positions ``qpos`` its camera is at the given pose.

        The arm's root body is moved (it is welded to its parent, the world or a hanging
        robot's carrier at rest at the world's origin, so this is a pose of the base).
        """
        m, d = self.model, self.data
        d.qpos[:] = qpos
        m.body_pos[self.arm_base_id] = 0.0
        m.body_quat[self.arm_base_id] = [1, 0, 0, 0]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        T_bc = np.eye(4)
        T_bc[:3, 3] = d.cam_xpos[self.camera_id]
        T_bc[:3, :3] = d.cam_xmat[self.camera_id].reshape(3, 3)
        T_wb = T_world_camera_mj @ np.linalg.inv(T_bc)
        m.body_pos[self.arm_base_id] = T_wb[:3, 3]
        m.body_quat[self.arm_base_id] = _quat_from_matrix(T_wb[:3, :3])
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)

    def place(self, body: str, pos, R: np.ndarray | None = None) -> None:
        """Bring a parked body into the scene at ``pos`` (and orientation ``R``)."""
        i = self.parkable[body]
        self.model.body_pos[i] = pos
        self.model.body_quat[i] = [1, 0, 0, 0] if R is None else _quat_from_matrix(R)
        g = self._body_geoms[i]
        self.model.geom_group[g] = self._geom_group0[g]

    def reset_layout(self) -> None:
        """Park every optional body and hide every geom placed per frame (out of sight and
        out of the renderer's groups)."""
        m = self.model
        m.body_pos[:] = self._body_pos0
        m.body_quat[:] = self._body_quat0
        m.geom_group[:] = self._geom_group0
        for geoms in self._body_geoms.values():
            m.geom_group[geoms] = HIDDEN_GROUP
        m.geom_group[self._dynamic_geoms] = HIDDEN_GROUP

    def apply_world(self, cfg: FrameConfig) -> None:
        """Light, materials and every body except the arm, from ``cfg``."""
        m = self.model
        self.reset_layout()
        # The detailed stranded mesh is centred on the span the camera looks at.
        b = self.variant_body_ids[cfg.wire_variant]
        m.body_pos[b] = [cfg.look_x_m, 0, WIRE_HEIGHT_M]
        m.geom_group[self._body_geoms[b]] = self._geom_group0[self._body_geoms[b]]
        m.body_pos[self.wire_body_id] = [cfg.look_x_m, 0, WIRE_HEIGHT_M]
        # Sun and sky light.
        el, az = np.radians(cfg.sun_elevation_deg), np.radians(cfg.sun_azimuth_deg)
        to_sun = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        self.sun_direction = to_sun
        rgb = color_temperature_rgb(cfg.color_temp_k)
        m.light_dir[self.sun_id] = -to_sun
        m.light_pos[self.sun_id] = np.array([0, 0, WIRE_HEIGHT_M]) + 3 * to_sun
        m.light_diffuse[self.sun_id] = np.clip(rgb * cfg.sun_intensity, 0, 1.5)
        m.light_specular[self.sun_id] = np.clip(rgb * cfg.sun_intensity * 0.8, 0, 1.5)
        m.light_ambient[self.sun_id] = 0
        sky_rgb = np.array([0.8, 0.88, 1.0]) * (1 - cfg.cloud_cover) + cfg.cloud_cover
        m.light_ambient[self.fill_id] = np.clip(sky_rgb * cfg.ambient * cfg.sky_brightness, 0, 1)
        m.light_diffuse[self.fill_id] = np.clip(sky_rgb * 0.15 * cfg.sky_brightness, 0, 1)
        m.light_specular[self.fill_id] = 0
        m.light_dir[self.fill_id] = [0.0, 0.0, -1.0]
        # Wire material (the colour lives in the texture, see wire_texture()).
        m.mat_specular[self.wire_mat_id] = cfg.wire_specular
        m.mat_shininess[self.wire_mat_id] = cfg.wire_shininess
        m.mat_reflectance[self.wire_mat_id] = cfg.wire_reflectance
        g = cfg.wire_gray
        m.mat_rgba[self.far_mat_id] = [g, g * 0.98, g * (0.97 - 0.15 * cfg.rust_amount), 1]
        m.mat_specular[self.far_mat_id] = cfg.wire_specular
        m.mat_shininess[self.far_mat_id] = cfg.wire_shininess
        m.mat_rgba[self.ground_mat_id] = [cfg.ground_gray / 0.3] * 3 + [1]
        m.mat_rgba[self.ground_mat_id] = np.clip(m.mat_rgba[self.ground_mat_id], 0, 1)
        # Broken strand, the line and its fittings, the robot.
        if cfg.broken_strand:
            self.place("broken_strand",
                       [cfg.look_x_m + cfg.broken_strand_x_m, 0, WIRE_HEIGHT_M - 0.006])
        self._apply_line(cfg)
        self._apply_robot(cfg)

    def _show(self, ids) -> None:
        self.model.geom_group[ids] = self._geom_group0[ids]

    def _segments(self, ids: np.ndarray, p0: np.ndarray, p1: np.ndarray, radius: float
                  ) -> None:
        """Cylinders ``ids`` from p0 to p1 (N, 3) in their body's frame, shown."""
        m = self.model
        d = p1 - p0
        m.geom_pos[ids] = (p0 + p1) / 2
        m.geom_quat[ids] = _quat_z_to(d)
        m.geom_size[ids] = np.stack([np.full(len(ids), radius),
                                     np.linalg.norm(d, axis=1) / 2, np.zeros(len(ids))], 1)
        self._show(ids)

    def _apply_line(self, cfg: FrameConfig) -> None:
        """The line frame, the towers with their strings, the conductors with spacers and
        yokes, the other earth wire, the far wire along its sag, the ground, the trees, the
        clamp and dampers at the nearest tower; materials and the haze's reach."""
        m = self.model
        fam = FAMILIES[cfg.tower_family]
        L, off = cfg.line_span_m, cfg.tower_offset_m
        at_clamp = cfg.obstacle == "clamp"

        def drop(x, catenary):
            s = np.mod(np.asarray(x, float) - off, L)
            return s * (L - s) / (2.0 * catenary)

        # The line frame: the wire's tangent at the look point is the world x axis; in a
        # clamp's saddle the wire is level and at the attachment's height.
        z_att = 0.0 if at_clamp else ground_wire_drop_m(0.0, off, L, cfg.gw_catenary_m)
        tilt = line_tilt_rad(off, L, cfg.gw_catenary_m, at_clamp)
        c, s = np.cos(tilt), np.sin(tilt)
        R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        lb = self.line_body_id
        m.body_pos[lb] = [cfg.look_x_m, 0, WIRE_HEIGHT_M]
        m.body_quat[lb] = [np.cos(tilt / 2), 0, np.sin(tilt / 2), 0]
        ye, ze = fam.earthwires[cfg.earthwire_index]
        base_z = z_att - (ze - EW_ASSEMBLY_M)  # the ground, the towers' feet
        self.line_tilt_rad, self.ground_depth_m = float(tilt), float(-base_z)
        m.geom_pos[self.ground_id] = [0, 0, base_z]
        # Towers: the nearest, the other end of the look point's span, one more beyond.
        sgn = np.copysign(1.0, off)
        xs = [off, off - sgn * L, off + sgn * L]
        self.towers_drawn = 0
        self.tower_members = self.tower_models[fam.name].members
        for i, x in enumerate(xs):
            if abs(x) > REACH_M + 60:
                continue
            self.towers_drawn += 1
            b = self.parkable[f"tower_{i}"]
            m.body_pos[b] = [x, -ye, base_z]
            m.body_quat[b] = [1, 0, 0, 0]
            g = self.tower_geoms[(i, fam.name)]
            self._show([g["lattice"], g[cfg.insulator], g[cfg.insulator + "_metal"]])
        # Phases: strings hang plumb from the crossarm tips, the bundle at their foot; the
        # sub-conductors sag between the towers.
        towers_in = [x for x in xs if abs(x) < REACH_M]
        nodes = _level_nodes(_NODES, towers_in)
        ls = string_length_m(fam, cfg.insulator)
        a = fam.bundle_spacing_m
        offsets = {1: [(0.0, 0.0)], 2: [(a / 2, 0.0), (-a / 2, 0.0)],
                   4: [(a / 2, a / 2), (-a / 2, a / 2), (-a / 2, -a / 2), (a / 2, -a / 2)]}[
                       cfg.bundle]
        r_c = cfg.conductor_diameter_mm / 2000.0
        dz_ph = drop(nodes, cfg.phase_catenary_m)
        spacers = self._spacer_positions(off, L, cfg.spacer_subspan_m)
        for p, (yp, zp) in enumerate(fam.phases):
            y, zb = yp - ye, base_z + zp - ls
            for k, (dy, dz) in enumerate(offsets):
                pts = np.stack([nodes, np.full(N_NODE, y + dy), zb + dz - dz_ph], 1)
                self._segments(self.phase_geoms[p, k], pts[:-1], pts[1:], r_c)
            if cfg.bundle > 1:
                for j, xsp in enumerate(spacers):
                    zs = zb - float(drop(xsp, cfg.phase_catenary_m))
                    ends = [np.array([xsp, y + dy, zs + dz]) for dy, dz in offsets]
                    pairs = [(0, 1)] if cfg.bundle == 2 else [(0, 1), (1, 2), (2, 3), (3, 0)]
                    for bar, (u, v) in enumerate(pairs):
                        g = self.spacer_geoms[p, j, bar]
                        d = ends[v] - ends[u]
                        m.geom_pos[g] = (ends[u] + ends[v]) / 2
                        m.geom_quat[g] = _quat_z_to(d[None])[0]
                        m.geom_size[g] = [0.02, 0.012, np.linalg.norm(d) / 2 - r_c]
                        self._show([g])
                for i, x in enumerate(xs):
                    if abs(x) <= REACH_M + 60:
                        g = self.yoke_geoms[i, p]
                        m.geom_pos[g] = [x, y, zb + (0.04 if cfg.bundle == 2 else 0.0)]
                        m.geom_quat[g] = [1, 0, 0, 0]
                        m.geom_size[g] = [0.008, a / 2 + 0.05,
                                          (a / 2 if cfg.bundle == 4 else 0.0) + 0.05]
                        self._show([g])
        # The other earth wire, on the family's other peak, with our wire's sag.
        dz_gw = drop(nodes, cfg.gw_catenary_m)
        for k, (yo, _) in enumerate(fam.earthwires):
            if k != cfg.earthwire_index:
                pts = np.stack([nodes, np.full(N_NODE, yo - ye), z_att - dz_gw], 1)
                self._segments(self.earthwire_geoms, pts[:-1], pts[1:], self.wire_radius_m)
        # Our wire beyond its mesh: along its sag (in the line frame), over the towers.
        half = WIRE_MESH_LENGTH_M / 2 - 0.002
        for side, sg in ((0, 1.0), (1, -1.0)):
            far = _level_nodes(np.r_[half, np.geomspace(1.5, REACH_M, N_FAR)],
                               [abs(x) for x in towers_in if x * sg > half])
            zs = z_att - drop(sg * far, cfg.gw_catenary_m)
            pts = (R @ np.stack([sg * far, np.zeros_like(far), zs], 0)).T
            pts[0] = [sg * half, 0.0, 0.0]  # continuing the mesh exactly
            self._segments(self.far_geoms[side], pts[:-1], pts[1:],
                           self.wire_radius_m * 0.97)
        # Trees beside the corridor, on the ground.
        for i, (x, y, h, sp, yaw) in enumerate(cfg.trees):
            b = self.parkable[f"tree_{i}"]
            m.body_pos[b] = [x, y, base_z]
            m.body_quat[b] = _quat_from_matrix(_rot_z(yaw))
            tpl = self.tree_templates[SPECIES[int(sp)]]
            ids = self.tree_geom_ids[i]
            m.geom_pos[ids] = tpl.pos * h
            m.geom_quat[ids] = tpl.quat
            m.geom_size[ids] = tpl.size * h
            self._show(ids[tpl.shown])
        # The nearest tower's suspension clamp on our wire, a damper either side of it.
        if abs(off) < REACH_M:
            xc = cfg.look_x_m + off
            self.place("clamp", [xc, 0, WIRE_HEIGHT_M])
            self.place("damper", [xc - sgn * cfg.damper_clamp_m, 0, WIRE_HEIGHT_M])
            self.place("damper_b", [xc + sgn * cfg.damper_clamp_m, 0, WIRE_HEIGHT_M])
        # Materials: weathered galvanised steel, insulators, conductors.
        mid = self.mat_ids
        m.mat_rgba[mid["tower_mat"]] = np.r_[np.full(3, min(1.0, cfg.steel_gray
                                                            / self._steel_tex_mean)), 1]
        m.mat_rgba[mid["hardware_mat"]] = np.r_[np.full(3, cfg.steel_gray), 1]
        if cfg.insulator == "disc":
            m.mat_rgba[mid["disc_mat"]] = DISC_RGBA[cfg.insulator_colour]
        else:
            m.mat_rgba[mid["composite_mat"]] = COMPOSITE_RGBA[cfg.insulator_colour]
        g = cfg.conductor_gray
        m.mat_rgba[mid["conductor_mat"]] = [g, g, g * 1.02, 1]

    @staticmethod
    def _spacer_positions(off: float, span: float, subspan: float) -> np.ndarray:
        """The ``N_SPACER`` spacer positions nearest the look point: each span divided into
        equal subspans near ``subspan``, a spacer in the middle of each."""
        n = max(1, int(round(span / subspan)))
        k0 = int(np.floor((-REACH_M - off) / span))
        x = np.concatenate([off + k * span + (np.arange(n) + 0.5) * span / n
                            for k in range(k0, k0 + int(2 * REACH_M / span) + 2)])
        return np.sort(x[np.argsort(np.abs(x))[:N_SPACER]])

    def _apply_robot(self, cfg: FrameConfig) -> None:
        """The chassis on the wire and its other arm beyond it, away from the look point."""
        m = self.model
        self.place("chassis", [cfg.look_x_m + cfg.chassis_x_m, 0, WIRE_HEIGHT_M],
                   _rot_x(cfg.chassis_roll_deg))
        pos, quat = self._other_arm_pose[1 if cfg.chassis_x_m >= 0 else -1]
        m.geom_pos[self.other_arm_geoms] = pos
        m.geom_quat[self.other_arm_geoms] = quat


def color_temperature_rgb(kelvin: float) -> np.ndarray:
    """Relative RGB of a black body at ``kelvin`` (Planck's law at 610, 550 and 465 nm),
    normalised so that the largest channel is 1."""
    lam = np.array([610e-9, 550e-9, 465e-9])
    h, c, k = 6.62607015e-34, 2.99792458e8, 1.380649e-23
    radiance = 1.0 / (lam**5 * (np.exp(h * c / (lam * k * kelvin)) - 1.0))
    white = 1.0 / (lam**5 * (np.exp(h * c / (lam * k * 6500.0)) - 1.0))
    rgb = radiance / white
    return rgb / rgb.max()
