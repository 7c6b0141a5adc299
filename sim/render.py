"""Offscreen rendering of the hand-eye camera: colour and segmentation from one scene update.

One :class:`FrameRenderer` per process (an OpenGL context is not shared across processes); worker
processes make their own after they start.  ``MUJOCO_GL`` defaults to ``egl`` (headless) unless
the user set it, and must be set before ``mujoco`` is first imported: ``import sim`` does that.

The OpenGL context is opened on the first render, in the process that renders, never when the
renderer is made: an env built in one process and used in another (Gymnasium's async vector
env builds one in the parent to read its spaces, then forks) works. A process forked from one
that had already opened a context cannot render (the driver's state does not survive a fork):
it gets a :class:`RenderError` at once that says to spawn instead.

Geoms that cannot show in the image are left out of the scene before it is drawn
(:meth:`FrameRenderer.hidden_geoms`): a geom is drawn when its bounding box meets the camera's
view frustum or when the shadow it casts can fall inside that frustum.  Every pixel of the
image is the same as with the full scene (a geom left out would have drawn no fragment and
written no shadow-map texel that a visible fragment reads); only the cost of drawing it is
saved.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

__all__ = ["FrameRenderer", "RenderError", "separated"]

_GL_OPENED_IN: int | None = None  # the pid of this process, once it has opened a GL context

# Culling margins (m): a geom is left out only when it is farther than this outside the view
# frustum, or its shadow is.  The shadow margin covers the shadow map's texels (2.4 mm at the
# scene's shadow clip and size) and the filtered lookup around a fragment, many times over.
CULL_MARGIN_M = 0.02
SHADOW_MARGIN_M = 0.05
_SWEEP_M = 1.0e4  # a shadow's reach along the light: beyond any far plane
_BIG = 1.0e10  # half-size of an infinite plane
_G = mujoco.mjtGeom
_PRIMITIVES = (_G.mjGEOM_PLANE, _G.mjGEOM_SPHERE, _G.mjGEOM_CAPSULE, _G.mjGEOM_ELLIPSOID,
               _G.mjGEOM_CYLINDER, _G.mjGEOM_BOX)
_NONE = np.empty(0, np.int32)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of broadcast rows (..., 3) (np.cross without its set-up cost)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _frustum_corners(pos: np.ndarray, xmat: np.ndarray, fovy_deg: float, near: float,
                     far: float, aspect: float) -> np.ndarray:
    """The 8 corners (near 4, far 4) of a MuJoCo camera's view frustum in the world, (8, 3)."""
    right, up, forward = xmat[:, 0], xmat[:, 1], -xmat[:, 2]  # MuJoCo cameras look along -z
    t = np.tan(np.radians(fovy_deg) / 2)
    sx = np.array([-1.0, 1.0, 1.0, -1.0])[:, None]
    sy = np.array([-1.0, -1.0, 1.0, 1.0])[:, None]
    rect = forward + sx * (t * aspect) * right + sy * t * up  # (4, 3) at unit distance
    return np.concatenate([pos + near * rect, pos + far * rect])


def _frustum_axes(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Face normals (5, 3) and edge directions (6, 3) of the frustum with ``corners``."""
    near, far = corners[:4], corners[4:]
    sides = far - near  # the 4 lateral edges; then the rectangles' two edge directions
    edges = np.concatenate([sides, [far[1] - far[0], far[3] - far[0]]])
    normals = np.concatenate([_cross(edges[4], edges[5])[None],
                              _cross(sides, far[[1, 2, 3, 0]] - far)])
    return normals, edges


def separated(corners: np.ndarray, centre: np.ndarray, R: np.ndarray, half: np.ndarray,
              sweeps: tuple[np.ndarray, ...] = (), view_margin: float = 0.0,
              sweep_margin: float = 0.0) -> np.ndarray:
    """Per box: is it outside the frustum with ``corners`` (:func:`_frustum_corners` order) by
    more than ``view_margin``, and so is the region it sweeps along each unit vector in
    ``sweeps`` (to ``_SWEEP_M``), by more than ``sweep_margin``?

    The separating axis test of two convex polytopes, exact for them: the candidate axes are
    the frustum's face normals, the box's axes, the cross products of the frustum's edges with
    the box's axes and, for a swept region, the sweep's cross products with both.  A box (or
    the region it sweeps) and the frustum are disjoint exactly when one of these separates
    them.

    corners (8, 3); centre (G, 3); R (G, 3, 3) world-from-box rotations (columns: the box's
    axes); half (G, 3) half-sizes.  Returns (G,) bool.
    """
    normals, edges = _frustum_axes(corners)
    g = len(centre)
    box = R.transpose(0, 2, 1)  # (G, 3, 3): rows are the box's axes
    parts = [np.broadcast_to(normals, (g, 5, 3)), box,
             _cross(edges[None, :, None, :], box[:, None, :, :]).reshape(g, 18, 3)]
    for s in sweeps:
        parts += [np.broadcast_to(_cross(edges, s), (g, 6, 3)), _cross(box, s)]
    axes = np.concatenate(parts, axis=1)  # (G, K, 3); not unit: margins are scaled below
    proj = np.einsum("gkj,cj->cgk", axes, corners)  # (8, G, K)
    f_lo, f_hi = proj.min(axis=0), proj.max(axis=0)
    c = np.einsum("gkj,gj->gk", axes, centre)
    r = np.einsum("gki,gi->gk", np.abs(axes @ R), half)
    length = np.sqrt(np.einsum("gkj,gkj->gk", axes, axes))
    usable = length > 1e-9  # a cross product of parallel directions separates nothing

    def apart(lo, hi, margin, k):
        gap = margin * length[:, :k]
        return np.any(usable[:, :k] & ((hi[:, :k] + gap < f_lo[:, :k])
                                       | (lo[:, :k] - gap > f_hi[:, :k])), axis=1)

    base = 26
    out = apart(c - r, c + r, view_margin, base)
    for i, s in enumerate(sweeps):
        keep = np.r_[0:base, base + 9 * i:base + 9 * (i + 1)]
        ax = axes[:, keep]
        shift = _SWEEP_M * (ax @ s)
        lo, hi = c[:, keep] - r[:, keep], c[:, keep] + r[:, keep]
        lo, hi = np.minimum(lo, lo + shift), np.maximum(hi, hi + shift)
        gap = sweep_margin * length[:, keep]
        out &= np.any(usable[:, keep] & ((hi + gap < f_lo[:, keep])
                                         | (lo - gap > f_hi[:, keep])), axis=1)
    return out


class _Culler:
    """Finds the geoms of a model's scene that cannot change a pixel of one camera's image
    (:meth:`hidden`).  Each primitive or mesh geom is bounded by a box in its own frame: from
    its size (read at every call: a frame may resize geoms), or its mesh's box."""

    def __init__(self, model: mujoco.MjModel, camera_id: int, aspect: float) -> None:
        m = self.model = model
        self.camera_id, self.aspect = camera_id, aspect
        t = m.geom_type
        self._boxed = np.isin(t, (*_PRIMITIVES, _G.mjGEOM_MESH))  # other geoms are kept
        self._mesh = t == _G.mjGEOM_MESH
        self._kind = {k: t == k for k in _PRIMITIVES}
        self._planar = np.isin(t, (_G.mjGEOM_PLANE, _G.mjGEOM_BOX))

    def _boxes(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(centre in the geom frame (G, 3), half-size (G, 3)) of geoms ``ids``."""
        m = self.model
        s = m.geom_size[ids]
        s0, s1, s2 = s[:, 0], s[:, 1], s[:, 2]
        kind = {k: v[ids] for k, v in self._kind.items()}
        half = np.where(kind[_G.mjGEOM_SPHERE][:, None], s[:, [0, 0, 0]], s)  # box, ellipsoid
        half[kind[_G.mjGEOM_CAPSULE]] = np.stack([s0, s0, s1 + s0], 1)[kind[_G.mjGEOM_CAPSULE]]
        half[kind[_G.mjGEOM_CYLINDER]] = np.stack([s0, s0, s1], 1)[kind[_G.mjGEOM_CYLINDER]]
        plane = kind[_G.mjGEOM_PLANE]
        half[plane] = np.stack([np.where(s0 > 0, s0, _BIG), np.where(s1 > 0, s1, _BIG),
                                np.zeros_like(s2)], 1)[plane]
        centre = np.zeros_like(half)
        mesh = self._mesh[ids]
        centre[mesh] = m.geom_aabb[ids[mesh], :3]
        half[mesh] = m.geom_aabb[ids[mesh], 3:]
        return centre, half

    def hidden(self, data: mujoco.MjData, opt: mujoco.MjvOption, shadows: bool) -> np.ndarray:
        """Ids of the geoms ``opt`` shows that cannot change a pixel of the camera's image:
        their box lies outside the camera's view frustum and, with ``shadows``, so does the
        region their shadow can reach (the box swept along each shadow-casting directional
        light), by more than the margins.  Nothing (an empty array) when the scene has what
        the test does not model: a reflective plane or box, a shadow-casting spot light, an
        orthographic camera or one given by intrinsics."""
        m, d, cam = self.model, data, self.camera_id
        if (m.cam_projection[cam] != mujoco.mjtProjection.mjPROJ_PERSPECTIVE
                or np.any(m.cam_sensorsize[cam] > 0)):
            return _NONE
        shown = np.asarray(opt.geomgroup)[np.clip(m.geom_group, 0, mujoco.mjNGROUP - 1)] != 0
        matid = m.geom_matid
        reflective = (matid >= 0) & (m.mat_reflectance[np.maximum(matid, 0)] > 0)
        if np.any(shown & self._planar & reflective):
            return _NONE
        sweeps = []
        if shadows:
            for i in np.flatnonzero(m.light_castshadow & m.light_active):
                if m.light_type[i] != mujoco.mjtLightType.mjLIGHT_DIRECTIONAL:
                    return _NONE
                sweeps.append(d.light_xdir[i] / np.linalg.norm(d.light_xdir[i]))
        ids = np.flatnonzero(shown & self._boxed).astype(np.int32)
        if not ids.size:
            return _NONE
        centre_local, half = self._boxes(ids)
        R = d.geom_xmat[ids].reshape(-1, 3, 3)
        centre = d.geom_xpos[ids] + np.einsum("gij,gj->gi", R, centre_local)
        extent = m.stat.extent
        corners = _frustum_corners(d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3),
                                   float(m.cam_fovy[cam]), m.vis.map.znear * extent,
                                   m.vis.map.zfar * extent, self.aspect)
        hide = separated(corners, centre, R, half, tuple(sweeps), CULL_MARGIN_M,
                         SHADOW_MARGIN_M)
        return ids[hide]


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

    def __init__(self, model: mujoco.MjModel, width: int, height: int, camera_id: int,
                 cull: bool = True) -> None:
        self.model = model
        self.camera_id = camera_id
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
        #: leave out geoms that cannot change a pixel (:meth:`hidden_geoms`); the images are
        #: the same either way
        self.cull = cull
        self._culler = _Culler(model, camera_id, width / height)
        self._hide_group = int(np.flatnonzero(np.asarray(self._opt.geomgroup) == 0)[0])
        self._camera_checked = False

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
        self._update_scene(data, shadows=True)
        mujoco.mjr_render(self._rect, self._scn, self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._con)
        rgb = np.flipud(self._rgb).copy()
        if not segmentation:
            return rgb, None
        return rgb, self._segmentation()

    def render_segmentation(self, data: mujoco.MjData) -> np.ndarray:
        """Only the geom id image (H, W) int32 (-1 background), without the RGB pass."""
        self._update_scene(data, shadows=False)  # the id pass draws no shadows
        return self._segmentation()

    def _update_scene(self, data: mujoco.MjData, shadows: bool) -> None:
        """The scene of ``data``, without the geoms that cannot change a pixel of this pass
        (with ``shadows``: of the colour pass, whose shadows reach farther than the geoms)."""
        self._current()
        m = self.model
        hidden = self.hidden_geoms(data, shadows) if self.cull else _NONE
        saved = m.geom_group[hidden].copy()
        m.geom_group[hidden] = self._hide_group  # for this update only
        try:
            mujoco.mjv_updateScene(m, data, self._opt, self._pert, self._cam,
                                   mujoco.mjtCatBit.mjCAT_ALL, self._scn)
        finally:
            m.geom_group[hidden] = saved
        if self.cull and not self._camera_checked:
            self._camera_checked = True
            if not self._frustum_as_drawn(data):
                self.cull = False  # the culling's frustum is not the one drawn: keep all
                self._update_scene(data, shadows)

    def hidden_geoms(self, data: mujoco.MjData, shadows: bool = True) -> np.ndarray:
        """Ids of the geoms this renderer shows that cannot change a pixel of its image in
        state ``data`` (with ``shadows``: of the colour pass, whose shadows reach farther)."""
        on = shadows and bool(self._scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW])
        return self._culler.hidden(data, self._opt, on)

    def _frustum_as_drawn(self, data: mujoco.MjData) -> bool:
        """Does the scene's camera have the frustum :meth:`hidden_geoms` assumes?"""
        m, c = self.model, self.camera_id
        cam, eye = self._scn.camera
        xmat = data.cam_xmat[c].reshape(3, 3)
        near = m.vis.map.znear * m.stat.extent
        # mjr_render draws a mono view from the average of the two eyes' cameras
        expect = [((cam.pos + eye.pos) / 2, data.cam_xpos[c]), (cam.forward, -xmat[:, 2]),
                  (eye.forward, -xmat[:, 2]), (cam.up, xmat[:, 1]), (eye.up, xmat[:, 1]),
                  (cam.frustum_near, near), (cam.frustum_far, m.vis.map.zfar * m.stat.extent),
                  (cam.frustum_top, near * np.tan(np.radians(m.cam_fovy[c]) / 2)),
                  (cam.frustum_bottom, -near * np.tan(np.radians(m.cam_fovy[c]) / 2)),
                  (cam.frustum_center, 0.0), (cam.frustum_width, 0.0)]
        return bool(self._scn.stereo == mujoco.mjtStereo.mjSTEREO_NONE
                    and not cam.orthographic
                    and all(np.allclose(a, b, rtol=1e-5, atol=1e-6) for a, b in expect))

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
