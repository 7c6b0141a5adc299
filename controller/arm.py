"""The Pinocchio model of the wiregrasp arm (``assets/robot/arm.xml``).

Pinocchio's MJCF parser (pin 4.1) turns every body into a ``BODY`` frame and every ``<site>`` into
an ``OP_FRAME`` (so ``groove_center`` and the rangefinder sites exist as frames), reads the
keyframes into ``model.referenceConfigurations`` and the joint armature/damping, but ignores
``<camera>``: the hand-eye camera is added here as two operational frames, its placement in its
parent body read from MuJoCo's compiled model (never retyped):

- ``hand_eye``     MuJoCo's camera convention: looks along its local -z, local +y is image up,
                   local +x is image right (u grows along +x).
- ``hand_eye_cv``  the vision convention used by the image-feature maths: x right (u), y down (v),
                   z forward (the optical axis). ``R_mujoco_cv = diag(1, -1, -1)``.

"World" in this module is the frame of ``arm_base`` (in ``arm.xml`` the two coincide). When the
arm is attached into a bigger world, pass ``T_world_base`` to the ``T_world_*`` functions.

Pinocchio's q order is its joint tree order; MuJoCo's qpos order is its own. The two are mapped
through joint names (:meth:`ArmModel.q_from_mujoco_qpos`), even though for ``arm.xml`` alone they
coincide. Joint velocity limits come from the ``velocity_limit_<joint>`` numerics in ``arm.xml``
(the one place they are written) and are copied into ``model.velocityLimit``.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

import assets
from conventions import R_MUJOCO_CV, Intrinsics

__all__ = [
    "ARM_XML",
    "ACTUATED_JOINTS",
    "SERVO_JOINTS",
    "CAMERA_NAME",
    "CAMERA_CV_FRAME",
    "GROOVE_FRAME",
    "HAND_BODIES",
    "ArmModel",
    "qpos_adr_from_mjmodel",
]

ARM_XML: Path = assets.path(assets.ROBOT_MJCF)

#: Every actuated joint, in Pinocchio's q order (also the actuator order in arm.xml).
ACTUATED_JOINTS: tuple[str, ...] = (
    "base_yaw",
    "shoulder_pitch",
    "elbow_pitch",
    "wrist_pitch",
    "wrist_roll",
    "clamp",
)
#: The joints that move the camera (the visual servo drives these; ``clamp`` only closes the jaw).
SERVO_JOINTS: tuple[str, ...] = ACTUATED_JOINTS[:5]

#: The bodies of the hand (below the wrist's roll): the parts of the arm that reach the wire.
HAND_BODIES: tuple[str, ...] = ("gripper", "clamp_lever")

CAMERA_NAME = "hand_eye"
CAMERA_CV_FRAME = "hand_eye_cv"
GROOVE_FRAME = "groove_center"


def qpos_adr_from_mjmodel(mjmodel: mujoco.MjModel, prefix: str = "") -> np.ndarray:
    """qpos addresses, in Pinocchio q order, of the arm joints in a MuJoCo model.

    ``prefix`` is the name prefix the arm got when it was attached into a bigger MjSpec.
    """
    adr = []
    for name in ACTUATED_JOINTS:
        jid = mujoco.mj_name2id(mjmodel, mujoco.mjtObj.mjOBJ_JOINT, prefix + name)
        if jid < 0:
            raise ValueError(
                f"joint {prefix + name!r} not found in the MuJoCo model; "
                f"pass the prefix the arm was attached with (got prefix={prefix!r})"
            )
        adr.append(int(mjmodel.jnt_qposadr[jid]))
    return np.array(adr, dtype=int)


def rotation_from_quat(quat_wxyz) -> np.ndarray:
    """The 3x3 rotation of a unit quaternion (w, x, y, z), MuJoCo's order."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat_wxyz, dtype=float))
    return rot.reshape(3, 3)


def _se3_from_pos_quat(pos: np.ndarray, quat_wxyz: np.ndarray) -> pin.SE3:
    return pin.SE3(rotation_from_quat(quat_wxyz), np.asarray(pos, dtype=float).copy())


class ArmModel:
    """Pinocchio model + data of the arm, with the camera and groove as operational frames.

    Attributes:
        model, data: ``pin.Model`` / ``pin.Data``.
        joint_names: ``ACTUATED_JOINTS`` (Pinocchio q order).
        q_index, v_index: joint name -> index into q / v.
        lower, upper: position limits (nq,) [rad].
        velocity_limit: (nv,) [rad/s], also in ``model.velocityLimit``.
        mujoco_qpos_adr: qpos address in the standalone ``arm.xml`` of each joint, Pinocchio order.
        home_q: the ``home`` keyframe as Pinocchio q (copy before writing into it).
        camera_frame_id, camera_cv_frame_id, groove_frame_id: Pinocchio frame ids.
        hand_boxes: the hand's collision geoms (``HAND_BODIES``) as boxes (their MuJoCo
            bounding boxes): (body frame id, placement in the body, half sizes).
    """

    def __init__(self, xml_path: str | Path = ARM_XML):
        xml_path = Path(xml_path)
        if not xml_path.is_file():
            raise FileNotFoundError(f"arm MJCF not found at {xml_path}; pass the path to arm.xml")
        self.xml_path = xml_path
        self.model: pin.Model = pin.buildModelFromMJCF(str(xml_path))
        mj = mujoco.MjModel.from_xml_path(str(xml_path))

        self.joint_names: tuple[str, ...] = ACTUATED_JOINTS
        self.q_index: dict[str, int] = {}
        self.v_index: dict[str, int] = {}
        for name in self.joint_names:
            if not self.model.existJointName(name):
                raise ValueError(f"joint {name!r} missing from the Pinocchio model of {xml_path}")
            joint = self.model.joints[self.model.getJointId(name)]
            if joint.nq != 1 or joint.nv != 1:
                raise ValueError(f"joint {name!r} must be 1-DoF (hinge or slide)")
            self.q_index[name] = joint.idx_q
            self.v_index[name] = joint.idx_v
        if self.model.nq != len(self.joint_names) or self.model.nv != len(self.joint_names):
            raise ValueError(
                f"expected nq = nv = {len(self.joint_names)}, got {self.model.nq}, {self.model.nv}"
            )

        # Velocity limits: the numerics in arm.xml are the single source.
        vel = np.array(self.model.velocityLimit, dtype=float)
        for name in self.joint_names:
            nid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_NUMERIC, f"velocity_limit_{name}")
            if nid < 0:
                raise ValueError(f"numeric 'velocity_limit_{name}' missing from {xml_path}")
            vel[self.v_index[name]] = float(mj.numeric_data[mj.numeric_adr[nid]])
        self.model.velocityLimit = vel
        self.velocity_limit = vel.copy()
        nid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_NUMERIC, "clamp_closed_rad")
        if nid < 0:
            raise ValueError(f"numeric 'clamp_closed_rad' missing from {xml_path}")
        #: the clamp is closed on the wire from this angle on (rad), as the env judges it
        self.clamp_closed_rad = float(mj.numeric_data[mj.numeric_adr[nid]])
        self.lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper = np.array(self.model.upperPositionLimit, dtype=float)

        # MuJoCo qpos address of every joint, in Pinocchio order.
        self.mujoco_qpos_adr = qpos_adr_from_mjmodel(mj)

        # The camera: pin 4.1's MJCF parser creates no frame for <camera>, so add it.
        cid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA_NAME)
        if cid < 0:
            raise ValueError(f"camera {CAMERA_NAME!r} missing from {xml_path}")
        body_name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, int(mj.cam_bodyid[cid]))
        parent_frame = self.model.getFrameId(body_name, pin.FrameType.BODY)
        parent_joint = self.model.frames[parent_frame].parentJoint
        T_body_cam = _se3_from_pos_quat(mj.cam_pos[cid], mj.cam_quat[cid])
        T_joint_cam = self.model.frames[parent_frame].placement * T_body_cam
        self.camera_frame_id = self.model.addFrame(
            pin.Frame(CAMERA_NAME, parent_joint, parent_frame, T_joint_cam, pin.FrameType.OP_FRAME)
        )
        T_joint_cam_cv = T_joint_cam * pin.SE3(R_MUJOCO_CV, np.zeros(3))
        self.camera_cv_frame_id = self.model.addFrame(
            pin.Frame(
                CAMERA_CV_FRAME, parent_joint, parent_frame, T_joint_cam_cv, pin.FrameType.OP_FRAME
            )
        )
        self.fovy_deg = float(mj.cam_fovy[cid])
        self.camera_resolution = tuple(int(x) for x in mj.cam_resolution[cid])

        self.hand_boxes: list[tuple[int, pin.SE3, np.ndarray]] = []
        for g in range(mj.ngeom):
            body = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, int(mj.geom_bodyid[g]))
            if body not in HAND_BODIES or not (mj.geom_contype[g] or mj.geom_conaffinity[g]):
                continue
            T = _se3_from_pos_quat(mj.geom_pos[g], mj.geom_quat[g])
            T = T * pin.SE3(np.eye(3), mj.geom_aabb[g, :3].copy())
            self.hand_boxes.append((self.model.getFrameId(body, pin.FrameType.BODY), T,
                                    mj.geom_aabb[g, 3:].copy()))
        if not self.hand_boxes:
            raise ValueError(f"no collision geom on the hand {HAND_BODIES} in {xml_path}")

        if not self.model.existFrame(GROOVE_FRAME):
            raise ValueError(f"site {GROOVE_FRAME!r} missing from {xml_path}")
        self.groove_frame_id = self.model.getFrameId(GROOVE_FRAME)
        self._shoulder_frame_id = self.model.getFrameId("shoulder_pitch", pin.FrameType.JOINT)

        # Home keyframe, read by MuJoCo (qpos order) and mapped to Pinocchio order.
        kid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_KEY, "home")
        if kid < 0:
            raise ValueError(f"keyframe 'home' missing from {xml_path}")
        self.home_q = self.q_from_mujoco_qpos(mj.key_qpos[kid])

        self.data: pin.Data = self.model.createData()

    # ---- configuration helpers -------------------------------------------------------------

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    def q_from_mujoco_qpos(
        self, qpos: np.ndarray, qpos_adr: np.ndarray | None = None
    ) -> np.ndarray:
        """Pinocchio q (nq,) from a MuJoCo qpos vector.

        ``qpos_adr`` gives the qpos address of each joint in Pinocchio order; default: the
        standalone arm.xml (``self.mujoco_qpos_adr``). For an arm attached into a world, use
        :func:`qpos_adr_from_mjmodel` on the world model.
        """
        adr = self.mujoco_qpos_adr if qpos_adr is None else np.asarray(qpos_adr, dtype=int)
        qpos = np.asarray(qpos, dtype=float)
        if qpos.ndim != 1 or qpos.shape[0] <= int(adr.max()):
            raise ValueError(f"qpos must be 1-D with more than {int(adr.max())} entries")
        q = np.zeros(self.model.nq)
        for name, a in zip(self.joint_names, adr, strict=True):
            q[self.q_index[name]] = qpos[a]
        return q

    def mujoco_qpos_from_q(
        self, q: np.ndarray, qpos: np.ndarray | None = None, qpos_adr: np.ndarray | None = None
    ) -> np.ndarray:
        """Write q into (a copy of) a MuJoCo qpos vector; the inverse of q_from_mujoco_qpos."""
        q = self._check_q(q)
        adr = self.mujoco_qpos_adr if qpos_adr is None else np.asarray(qpos_adr, dtype=int)
        out = np.zeros(int(adr.max()) + 1) if qpos is None else np.array(qpos, dtype=float)
        for name, a in zip(self.joint_names, adr, strict=True):
            out[a] = q[self.q_index[name]]
        return out

    def random_q(self, rng=None) -> np.ndarray:
        """A configuration drawn uniformly within the position limits."""
        rng = np.random.default_rng(rng)
        return rng.uniform(self.lower, self.upper)

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """``pin.integrate(model, q, v * dt)`` (never q + v)."""
        v = np.asarray(v, dtype=float)
        if v.shape != (self.model.nv,):
            raise ValueError(f"v must have shape ({self.model.nv},), got {v.shape}")
        return pin.integrate(self.model, self._check_q(q), v * dt)

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,):
            raise ValueError(f"q must have shape ({self.model.nq},), got {q.shape}")
        return q

    # ---- kinematics --------------------------------------------------------------------------

    def _placement(self, q: np.ndarray, frame_id: int, T_world_base: pin.SE3 | None) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, self._check_q(q))
        T_base_frame = pin.SE3(self.data.oMf[frame_id])
        return T_base_frame if T_world_base is None else T_world_base * T_base_frame

    def T_world_camera_mujoco(self, q: np.ndarray, T_world_base: pin.SE3 | None = None) -> pin.SE3:
        """Camera pose, MuJoCo convention (looks along -z, y up); equals data.cam_xpos/xmat."""
        return self._placement(q, self.camera_frame_id, T_world_base)

    def T_world_camera_cv(self, q: np.ndarray, T_world_base: pin.SE3 | None = None) -> pin.SE3:
        """Camera pose, vision convention (x right, y down, z forward)."""
        return self._placement(q, self.camera_cv_frame_id, T_world_base)

    def T_world_groove(self, q: np.ndarray, T_world_base: pin.SE3 | None = None) -> pin.SE3:
        """Pose of ``groove_center``: origin on the seated wire's axis, x along the wire."""
        return self._placement(q, self.groove_frame_id, T_world_base)

    def camera_jacobian_cv(self, q: np.ndarray) -> np.ndarray:
        """(6, nv) Jacobian of the CV camera frame in pin.LOCAL: [v; ω] expressed in that frame."""
        q = self._check_q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobian(
            self.model, self.data, self.camera_cv_frame_id, pin.ReferenceFrame.LOCAL
        ).copy()

    def hand_extent(self, q: np.ndarray, u: np.ndarray) -> tuple[tuple[float, float],
                                                                   tuple[np.ndarray, np.ndarray]]:
        """The hand's reach along the unit vector ``u`` (base frame): the lowest and highest
        coordinate ``u . p`` of its collision boxes (m, from the base's origin), and the
        (nv,) rate of each, ``u . dp/dt`` per joint velocity, for the point of the box that
        reaches there (the hand is rigid while it servos: the clamp open)."""
        return self.hand_extents(q, [u])[0]

    def hand_extents(self, q: np.ndarray, us) -> list[tuple[tuple[float, float],
                                                            tuple[np.ndarray, np.ndarray]]]:
        """:meth:`hand_extent` along each unit vector of ``us``, the kinematics computed
        once (not at all for none)."""
        q = self._check_q(q)
        if not us:
            return []
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        boxes = [(fid, self.data.oMf[fid] * T_body_box, half)
                 for fid, T_body_box, half in self.hand_boxes]
        jacobians: dict[int, np.ndarray] = {}
        out = []
        for u in us:
            u = np.asarray(u, dtype=float)
            best = [(np.inf, None, None), (-np.inf, None, None)]
            for fid, T, half in boxes:
                reach = float(np.abs(T.rotation.T @ u) @ half)
                centre = float(u @ T.translation)
                for k, sign in ((0, -1.0), (1, 1.0)):
                    value = centre + sign * reach
                    if sign * value > sign * best[k][0]:
                        corner = T.translation + sign * T.rotation @ (
                            np.sign(T.rotation.T @ u) * half)
                        best[k] = (value, fid, corner)
            rates = []
            for _, fid, point in best:
                if fid not in jacobians:
                    jacobians[fid] = pin.getFrameJacobian(
                        self.model, self.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                J = jacobians[fid]
                r = point - self.data.oMf[fid].translation
                rates.append(u @ (J[:3] - pin.skew(r) @ J[3:]))
            out.append(((best[0][0], best[1][0]), (rates[0], rates[1])))
        return out

    def reach_along(self, q: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray]:
        """How far the groove stands out from the shoulder's pivot along the unit vector ``u``
        (base frame, m), and its (nv,) rate per joint velocity."""
        u = np.asarray(u, dtype=float)
        q = self._check_q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        rows = []
        for fid in (self.groove_frame_id, self._shoulder_frame_id):
            rows.append((self.data.oMf[fid].translation, pin.getFrameJacobian(
                self.model, self.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]))
        (p_g, J_g), (p_s, J_s) = rows
        return float(u @ (p_g - p_s)), u @ (J_g - J_s)

    @property
    def intrinsics(self) -> Intrinsics:
        """The hand-eye camera's pinhole intrinsics at its MJCF resolution and fovy."""
        w, h = self.camera_resolution
        return Intrinsics(w, h, self.fovy_deg)
