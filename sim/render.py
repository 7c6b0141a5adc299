"""Offscreen rendering of the hand-eye camera: colour and segmentation from one scene update.

One :class:`FrameRenderer` per process (an OpenGL context is not shared across processes); worker
processes make their own after they start.  ``MUJOCO_GL`` defaults to ``egl`` (headless) unless
the user set it, and must be set before ``mujoco`` is first imported: ``import sim`` does that.

The OpenGL context is opened on the first render, in the process that renders, never when the
renderer is made: an env built in one process and used in another (Gymnasium's async vector
env builds one in the parent to read its spaces, then forks) works. A process forked from one
that had already opened a context cannot render (the driver's state does not survive a fork):
it gets a :class:`RenderError` at once that says to spawn instead.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

__all__ = ["FrameRenderer", "RenderError"]

_GL_OPENED_IN: int | None = None  # the pid of this process, once it has opened a GL context


class RenderError(RuntimeError):
    """The renderer cannot run in this process; the message says what to do."""


def _check_gl_process() -> None:
    if _GL_OPENED_IN is not None and _GL_OPENED_IN != os.getpid():
        raise RenderError(
            f"this process (pid {os.getpid()}) was forked from one that had already opened an "
            f"OpenGL context (pid {_GL_OPENED_IN}), and MuJoCo's renderer cannot be used across "
            "a fork: start worker processes with the 'spawn' method, e.g. gym.make_vec(..., "
            "vectorization_mode='async', vector_kwargs={'context': 'spawn'}), or make the env "
            "before anything renders in the parent")


class FrameRenderer:
    """Renders RGB and a per-pixel geom id image of one camera of a model."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, camera_id: int) -> None:
        self.model = model
        self.width, self.height = width, height
        self._gl = None  # opened on first use, in the process that renders (module docstring)
        self._scn = mujoco.MjvScene(model, maxgeom=4000)
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = camera_id
        self._pert = mujoco.MjvPerturb()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._ids = np.empty((height, width, 3), dtype=np.uint8)
        # Show groups 0-2 (visual geoms); group 3 holds collision-only geoms.
        self._opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
        self._opt.sitegroup[:] = 0  # sites are markers for the physics, not for the camera
        self._opt.geomgroup[:] = 0
        self._opt.geomgroup[:3] = 1

    def _current(self) -> None:
        """Make this renderer's GL context current, opening it (and uploading the model's
        textures) on first use."""
        global _GL_OPENED_IN
        if self._gl is None:
            _check_gl_process()
            self._gl = mujoco.GLContext(max(self.width, 1), max(self.height, 1))
            self._gl.make_current()
            self._pid = _GL_OPENED_IN = os.getpid()
            self._con = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        else:
            _check_gl_process()
            self._gl.make_current()

    def upload_texture(self, tex_id: int) -> None:
        self._current()
        mujoco.mjr_uploadTexture(self.model, self._con, tex_id)

    def render(self, data: mujoco.MjData, segmentation: bool = True):
        """``(rgb (H, W, 3) uint8, geom_ids (H, W) int32 or None)``; geom id -1 is background."""
        self._update_scene(data)
        mujoco.mjr_render(self._rect, self._scn, self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._con)
        rgb = np.flipud(self._rgb).copy()
        if not segmentation:
            return rgb, None
        return rgb, self._segmentation()

    def render_segmentation(self, data: mujoco.MjData) -> np.ndarray:
        """Only the geom id image (H, W) int32 (-1 background), without the RGB pass."""
        self._update_scene(data)
        return self._segmentation()

    def _update_scene(self, data: mujoco.MjData) -> None:
        self._current()
        mujoco.mjv_updateScene(self.model, data, self._opt, self._pert, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scn)

    def _segmentation(self) -> np.ndarray:
        """The geom id pass of the scene last updated."""
        flags = self._scn.flags
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        try:
            mujoco.mjr_render(self._rect, self._scn, self._con)
            mujoco.mjr_readPixels(self._ids, None, self._rect, self._con)
        finally:
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 0
            flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 0
        ids = np.flipud(self._ids).astype(np.int32)
        segid = ids[..., 0] | (ids[..., 1] << 8) | (ids[..., 2] << 16)
        n = self._scn.ngeom
        lut = np.full(n + 1, -1, dtype=np.int32)
        geoms = self._scn.geoms
        for k in range(n):
            g = geoms[k]
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut[g.segid + 1] = g.objid
        return lut[np.clip(segid, 0, n)]

    def close(self) -> None:
        if self._gl is not None and self._pid == os.getpid():  # a forked copy only forgets it
            self._gl.make_current()
            self._con.free()
            self._gl.free()
        self._gl = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass
