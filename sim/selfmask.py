"""The robot's own body in the hand-eye camera's view: the camera-frame self mask.

The gripper (the jaw with its grooved rollers and roller plates, the clamp post and the clamp
lever) is rigid on the camera, so the pixels it covers depend on the clamp's angle alone. The
self mask is their union over every clamp angle a camera frame can show with the clamp open:
from 0 (the closed loop's open clamp) up to the largest angle of the still frames' posture
randomisation (``sim.config.ARM_DQ_MAX`` of the clamp's range), grown by ``GROW_PX`` pixels.
These are the pixels every vision method disregards (docs/CONVENTIONS.md §1), on still frames
and in the closed loop alike. ``wiregrasp self-mask`` (``make self-mask``) renders it from the
robot model; it ships as ``assets/robot/self_mask.png`` (255 on the robot, 0 elsewhere).
"""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

from conventions import IMAGE_HEIGHT, IMAGE_WIDTH

from .config import ARM_DQ_MAX
from .render import FrameRenderer
from .scene import ARM_PREFIX, SceneOptions, WireScene

__all__ = ["GROW_PX", "RIGID_BODIES", "clamp_angles", "build_self_mask"]

GROW_PX = 2  # the mask is grown by this much: the sensor's blur spreads the gripper's edges
RIGID_BODIES = ("gripper", "clamp_lever")  # the camera's body and the lever hinged on it


def clamp_angles(scene: WireScene, samples: int) -> np.ndarray:
    """The clamp angles (rad) a camera frame can show with the clamp open: ``samples`` from 0
    to the largest angle the still frames' posture randomisation draws."""
    m = scene.model
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, ARM_PREFIX + "clamp")
    lo, hi = m.jnt_range[j]
    home = scene.home_qpos[m.jnt_qposadr[j]]
    top = min(hi, home + ARM_DQ_MAX * min(1.0, (hi - lo) / 2))  # as FrameMaker._arm_qpos
    return np.linspace(max(lo, home), top, samples)


def build_self_mask(width: int = IMAGE_WIDTH, height: int = IMAGE_HEIGHT, samples: int = 16,
                    grow_px: int = GROW_PX) -> np.ndarray:
    """(height, width) bool: where the robot's rigid gripper can be in view (module doc)."""
    scene = WireScene(SceneOptions(width=width, height=height))
    renderer = FrameRenderer(scene.model, width, height, scene.camera_id)
    m, d = scene.model, scene.data
    try:
        scene.reset_layout()
        bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ARM_PREFIX + b)
                  for b in RIGID_BODIES]
        own = np.flatnonzero(np.isin(m.geom_bodyid, bodies))
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, ARM_PREFIX + "clamp")
        union = np.zeros((height, width), bool)
        for angle in clamp_angles(scene, samples):
            d.qpos[:] = scene.home_qpos
            d.qpos[m.jnt_qposadr[j]] = angle
            mujoco.mj_kinematics(m, d)
            mujoco.mj_camlight(m, d)
            union |= np.isin(renderer.render_segmentation(d), own)
    finally:
        renderer.close()
    k = 2 * int(grow_px) + 1
    return cv2.dilate(union.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
