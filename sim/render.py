"""Offscreen rendering of the hand-eye camera: colour, depth and segmentation from one scene
update.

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
saved.  A large textured mesh (the wire's strands, 1 m of them, of which a frame sees a few
tens of centimetres) is tested in slabs, and only the run of slabs that can show is drawn, from
a display list of the same triangles in the same order (PyOpenGL, MuJoCo's own dependency).
A headlight with no ambient, diffuse or specular colour (the scene's) is left out too: it adds
exactly zero to every colour.

With the headless back-ends (``egl``, ``osmesa``) every OpenGL call of a renderer runs on one
thread of its own, which holds the context for the renderer's life; :meth:`FrameRenderer.
render_async` hands it a frame and returns at once, so that the caller can compute what does not
need the pixels (the sky of the camera's pose) while the driver draws: MuJoCo's renderer
releases Python's lock while it draws.  The pixels are the same as when drawn on the caller's
thread.  With other back-ends (``glfw``, whose windows belong to the main thread) the calls run
on the caller's thread.

The colour pass also reads back the depth buffer (MuJoCo renders no depth of field, its issue
1526: the camera model of ``sim.camera`` blurs by depth after rendering) and converts it to the
distance along the optical axis in metres, as ``mujoco.Renderer`` does: ``z = near / (1 - d (1 -
near / far))`` with MuJoCo's clip planes (``znear`` and ``zfar`` times the model's extent).
Pixels that no geom covers read the far plane.
"""

from __future__ import annotations

import os
import time
from collections import OrderedDict
from concurrent.futures import Future, ThreadPoolExecutor

import cv2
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
# A textured mesh of at least PIECE_MIN_FACES faces is drawn in PIECES slabs (_MeshPieces).
PIECES = 16
PIECE_MIN_FACES = 2000
SLAB_LIST_FACES = 300_000  # the slab lists kept: about 30 MB of vertex data in the driver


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

    Most boxes of a scene lie far from the view: a box whose bounding sphere (and the region it
    sweeps) lies beyond one of the frustum's faces by more than the margins (and a slack for
    rounding) is separated on that face's axis whatever its orientation, and only the others
    go through the full test.  The answer is the same either way: the sphere's interval on an
    axis holds the box's.
    """
    axes = _frustum_axes(corners)
    sure = _sphere_separated(corners, axes[0], centre, np.sqrt((half * half).sum(axis=1)),
                             sweeps, view_margin, sweep_margin)
    out = sure.copy()
    rest = np.flatnonzero(~sure)
    if rest.size:
        out[rest] = _separated_boxes(corners, axes, centre[rest], R[rest], half[rest], sweeps,
                                     view_margin, sweep_margin)
    return out


_SLACK_M = 1e-6  # the sphere pre-test's allowance for rounding (m): far above float64's


def _sphere_separated(corners: np.ndarray, normals: np.ndarray, centre: np.ndarray,
                      radius: np.ndarray, sweeps: tuple[np.ndarray, ...], view_margin: float,
                      sweep_margin: float) -> np.ndarray:
    """Per sphere: is it, and the region it sweeps along each of ``sweeps``, beyond a face of
    the frustum (on the axes of its 5 face normals) by more than the margins?  A box inside
    the sphere is then separated by :func:`_separated_boxes` too (on the same axis)."""
    length = np.sqrt((normals * normals).sum(axis=1))  # (5,)
    proj = corners @ normals.T  # (8, 5)
    f_lo, f_hi = proj.min(axis=0), proj.max(axis=0)
    c = centre @ normals.T  # (G, 5)
    r = radius[:, None] * length + _SLACK_M * length

    def apart(lo, hi, margin):
        gap = margin * length
        return np.any((hi + gap < f_lo) | (lo - gap > f_hi), axis=1)

    out = apart(c - r, c + r, view_margin)
    for s in sweeps:
        shift = _SWEEP_M * (normals @ s)  # (5,)
        lo, hi = c - r, c + r
        out &= apart(np.minimum(lo, lo + shift), np.maximum(hi, hi + shift), sweep_margin)
    return out


def _separated_boxes(corners: np.ndarray, axes: tuple[np.ndarray, np.ndarray],
                     centre: np.ndarray, R: np.ndarray, half: np.ndarray,
                     sweeps: tuple[np.ndarray, ...], view_margin: float, sweep_margin: float
                     ) -> np.ndarray:
    """:func:`separated` by the full separating axis test, box by box (``axes``: the
    frustum's :func:`_frustum_axes`)."""
    normals, edges = axes
    g = len(centre)
    box = R.transpose(0, 2, 1)  # (G, 3, 3): rows are the box's axes
    parts = [np.broadcast_to(normals, (g, 5, 3)), box,
             _cross(edges[None, :, None, :], box[:, None, :, :]).reshape(g, 18, 3)]
    for s in sweeps:
        parts += [np.broadcast_to(_cross(edges, s), (g, 6, 3)), _cross(box, s)]
    axes = np.concatenate(parts, axis=1)  # (G, K, 3); not unit: margins are scaled below
    proj = (corners @ axes.reshape(-1, 3).T).reshape(8, *axes.shape[:2])  # (8, G, K)
    f_lo, f_hi = proj.min(axis=0), proj.max(axis=0)
    c = (axes @ centre[:, :, None])[..., 0]
    r = (np.abs(axes @ R) @ half[:, :, None])[..., 0]
    length = np.sqrt((axes * axes).sum(axis=-1))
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


class _MeshPieces:
    """A large textured mesh as ``PIECES`` slabs across its longest axis, so that a frame draws
    only the slabs it needs (:meth:`arrays`).

    Each face belongs to the slab of its centroid; a slab's box (in the mesh's frame, which is
    its geoms' frame) bounds its faces' vertices.  The faces of slabs i..j are drawn from the
    vertices, normals and texture coordinates of MuJoCo's own list of the mesh
    (``mjr_uploadMesh``): the same triangles in the same order, only those of the other slabs
    left out.
    """

    def __init__(self, model: mujoco.MjModel, mesh_id: int) -> None:
        m = model
        self.mesh_id = mesh_id
        fa, fn = m.mesh_faceadr[mesh_id], m.mesh_facenum[mesh_id]
        faces = slice(fa, fa + fn)
        vert = m.mesh_vert[m.mesh_vertadr[mesh_id] + m.mesh_face[faces]]  # (F, 3, 3)
        self._vert = np.ascontiguousarray(vert, np.float32)
        self._normal = np.ascontiguousarray(
            m.mesh_normal[m.mesh_normaladr[mesh_id] + m.mesh_facenormal[faces]], np.float32)
        self._texcoord = np.ascontiguousarray(
            m.mesh_texcoord[m.mesh_texcoordadr[mesh_id] + m.mesh_facetexcoord[faces]],
            np.float32)
        lo, hi = vert.min(axis=(0, 1)), vert.max(axis=(0, 1))
        axis = int(np.argmax(hi - lo))
        along = (vert.mean(axis=1)[:, axis] - lo[axis]) / max(hi[axis] - lo[axis], 1e-12)
        self._slab = np.clip((along * PIECES).astype(int), 0, PIECES - 1)
        self.present = np.array([np.any(self._slab == k) for k in range(PIECES)])
        self.centre = np.zeros((PIECES, 3))
        self.half = np.zeros((PIECES, 3))
        for k in np.flatnonzero(self.present):
            pts = vert[self._slab == k].reshape(-1, 3)
            self.centre[k] = (pts.max(axis=0) + pts.min(axis=0)) / 2
            self.half[k] = (pts.max(axis=0) - pts.min(axis=0)) / 2
        self.bounds = (lo, hi)

    def arrays(self, first: int, last: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(vertices (N, 3), normals (N, 3), texture coordinates (N, 2)) float32 of the faces
        of slabs ``first``..``last``, three rows a face, in the mesh's face order."""
        f = (self._slab >= first) & (self._slab <= last)
        return (self._vert[f].reshape(-1, 3), self._normal[f].reshape(-1, 3),
                self._texcoord[f].reshape(-1, 2))


def _compile_triangles(gl, vert: np.ndarray, normal: np.ndarray, tex: np.ndarray) -> int:
    """A display list drawing the triangles given by rows of ``vert``, ``normal``, ``tex``
    (GL_TRIANGLES from client-side arrays, read into the list when it is compiled)."""
    lst = gl.glGenLists(1)
    gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)  # client-side arrays, as mjr_render leaves it
    gl.glClientActiveTexture(gl.GL_TEXTURE0)
    arrays = (gl.GL_VERTEX_ARRAY, gl.GL_NORMAL_ARRAY, gl.GL_TEXTURE_COORD_ARRAY)
    for a in arrays:
        gl.glEnableClientState(a)
    try:
        gl.glVertexPointer(3, gl.GL_FLOAT, 0, vert)
        gl.glNormalPointer(gl.GL_FLOAT, 0, normal)
        gl.glTexCoordPointer(2, gl.GL_FLOAT, 0, tex)
        gl.glNewList(lst, gl.GL_COMPILE)
        gl.glDrawArrays(gl.GL_TRIANGLES, 0, len(vert))
        gl.glEndList()
    finally:
        for a in arrays:
            gl.glDisableClientState(a)
    return lst


class _Culler:
    """Finds the geoms of a model's scene that cannot change a pixel of one camera's image,
    and the slabs of the large meshes that can (:meth:`hidden`).  Each primitive or mesh geom
    is bounded by a box in its own frame: from its size (read at every call: a frame may resize
    geoms), its mesh's box, or the boxes of its mesh's slabs."""

    def __init__(self, model: mujoco.MjModel, camera_id: int, aspect: float) -> None:
        m = self.model = model
        self.camera_id, self.aspect = camera_id, aspect
        t = m.geom_type
        self._boxed = np.isin(t, (*_PRIMITIVES, _G.mjGEOM_MESH))  # other geoms are kept
        self._mesh = t == _G.mjGEOM_MESH
        self._kind = {k: t == k for k in _PRIMITIVES}
        self._planar = np.isin(t, (_G.mjGEOM_PLANE, _G.mjGEOM_BOX))
        self._layout_key: tuple | None = None
        self._layout_value: tuple | None = None
        #: geom id -> the slabs of its mesh, for the large textured meshes
        self.pieces: dict[int, _MeshPieces] = {}
        by_mesh: dict[int, _MeshPieces] = {}
        for g in np.flatnonzero(self._mesh):
            mesh = int(m.geom_dataid[g])
            if m.mesh_facenum[mesh] < PIECE_MIN_FACES or m.mesh_texcoordadr[mesh] < 0:
                continue
            if mesh not in by_mesh:
                by_mesh[mesh] = _MeshPieces(m, mesh)
            lo, hi = by_mesh[mesh].bounds
            # the slabs' boxes are in the mesh's frame: it must be the geom's (MuJoCo >= 3)
            if np.allclose(m.geom_aabb[g], np.r_[(hi + lo) / 2, (hi - lo) / 2], atol=1e-6):
                self.pieces[int(g)] = by_mesh[mesh]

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

    def hidden(self, data: mujoco.MjData, opt: mujoco.MjvOption, shadows: bool
               ) -> tuple[np.ndarray, dict[int, tuple[int, int]]]:
        """``(ids, slabs)``: the ids of the geoms ``opt`` shows that cannot change a pixel of
        the camera's image, and for each large mesh geom that can, the first and last of its
        slabs that can (only when some cannot).

        A box cannot change a pixel when it lies outside the camera's view frustum and, with
        ``shadows``, so does the region its shadow can reach (the box swept along each
        shadow-casting directional light), by more than the margins.  Nothing is left out
        when the scene has what the test does not model: a reflective plane or box, a
        shadow-casting spot light, an orthographic camera or one given by intrinsics."""
        m, d, cam = self.model, data, self.camera_id
        if (m.cam_projection[cam] != mujoco.mjtProjection.mjPROJ_PERSPECTIVE
                or np.any(m.cam_sensorsize[cam] > 0)):
            return _NONE, {}
        sweeps = []
        if shadows:
            for i in np.flatnonzero(m.light_castshadow & m.light_active):
                if m.light_type[i] != mujoco.mjtLightType.mjLIGHT_DIRECTIONAL:
                    return _NONE, {}
                sweeps.append(d.light_xdir[i] / np.linalg.norm(d.light_xdir[i]))
        layout = self._layout(opt)
        if layout is None:
            return _NONE, {}
        ids, owner, slab_of, centre_local, half, n_whole = layout
        R = d.geom_xmat[ids[owner]].reshape(-1, 3, 3)
        centre = d.geom_xpos[ids[owner]] + (R @ centre_local[:, :, None])[..., 0]
        extent = m.stat.extent
        corners = _frustum_corners(d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3),
                                   float(m.cam_fovy[cam]), m.vis.map.znear * extent,
                                   m.vis.map.zfar * extent, self.aspect)
        hide_box = separated(corners, centre, R, half, tuple(sweeps), CULL_MARGIN_M,
                             SHADOW_MARGIN_M)
        hide = np.zeros(len(ids), bool)
        hide[owner[:n_whole]] = hide_box[:n_whole]
        slabs = {}
        for k in np.unique(owner[n_whole:]):
            mine = owner == k
            kept = slab_of[mine & ~hide_box]
            present = np.flatnonzero(self.pieces[int(ids[k])].present)
            hide[k] = not kept.size
            if kept.size and (kept.min(), kept.max()) != (present[0], present[-1]):
                slabs[int(ids[k])] = (int(kept.min()), int(kept.max()))
        return ids[hide], slabs

    def _layout(self, opt: mujoco.MjvOption) -> tuple | None:
        """The boxes to test, for the geoms ``opt`` shows in the model as it is now: (geom
        ids, box -> index in ids, box -> slab or -1, box centres and half-sizes in the geom
        frame, how many boxes are whole geoms (the slabs follow)); None when a reflective
        plane or box is shown.  Kept until the geoms' groups, sizes or materials change."""
        m = self.model
        key = (bytes(np.asarray(opt.geomgroup)), m.geom_group.tobytes(), m.geom_size.tobytes(),
               m.mat_reflectance.tobytes())
        if self._layout_key == key:
            return self._layout_value
        shown = np.asarray(opt.geomgroup)[np.clip(m.geom_group, 0, mujoco.mjNGROUP - 1)] != 0
        matid = m.geom_matid
        reflective = (matid >= 0) & (m.mat_reflectance[np.maximum(matid, 0)] > 0)
        ids = np.flatnonzero(shown & self._boxed).astype(np.int32)
        if np.any(shown & self._planar & reflective) or not ids.size:
            value = None
        else:
            centre_local, half = self._boxes(ids)
            pieced = np.array([int(g) in self.pieces for g in ids])
            whole = np.flatnonzero(~pieced)
            extra = [(k, sl) for k in np.flatnonzero(pieced)
                     for sl in np.flatnonzero(self.pieces[int(ids[k])].present)]
            owner = np.r_[whole, [k for k, _ in extra]].astype(int)
            slab_of = np.r_[np.full(len(whole), -1), [sl for _, sl in extra]].astype(int)
            pieces = [self.pieces[int(ids[k])] for k, _ in extra]
            centre_local = np.concatenate(
                [centre_local[whole], np.array([pc.centre[sl] for pc, (_, sl)
                                                in zip(pieces, extra, strict=True)])
                 .reshape(-1, 3)])
            half = np.concatenate(
                [half[whole], np.array([pc.half[sl] for pc, (_, sl)
                                        in zip(pieces, extra, strict=True)]).reshape(-1, 3)])
            value = (ids, owner, slab_of, centre_local, half, len(whole))
        self._layout_key, self._layout_value = key, value
        return value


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


def _own_gl_thread() -> bool:
    """Whether the renderers of this process draw on a thread of their own (the headless
    back-ends, which allow a context on any thread)."""
    return os.environ.get("MUJOCO_GL", "egl").lower() in ("egl", "osmesa")


class _Done(Future):
    """A future already holding its result: :meth:`FrameRenderer.render_async` without a GL
    thread."""

    def __init__(self, fn, *args) -> None:
        super().__init__()
        try:
            self.set_result(fn(*args))
        except BaseException as e:  # noqa: BLE001 - re-raised by result()
            self.set_exception(e)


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
        self._depth = np.empty((height, width), dtype=np.float32)
        # Show groups 0-2 (visual geoms); group 3 holds collision-only geoms.
        self._opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
        self._opt.sitegroup[:] = 0  # sites are markers for the physics, not for the camera
        self._opt.geomgroup[:] = 0
        self._opt.geomgroup[:3] = 1
        #: leave out what cannot change a pixel (the geoms of :meth:`hidden_geoms`, the slabs
        #: of large meshes out of view, a black headlight); the images are the same either way
        self.cull = cull
        self._culler = _Culler(model, camera_id, width / height)
        self._hide_group = int(np.flatnonzero(np.asarray(self._opt.geomgroup) == 0)[0])
        self._camera_checked = False
        self._gl_module = None
        self.last_timings: dict[str, float] = {}
        self._slab_lists: OrderedDict[tuple[int, int, int], tuple[int, int]] = OrderedDict()
        self._slab_asked: OrderedDict[tuple[int, int, int], None] = OrderedDict()
        self._thread: ThreadPoolExecutor | None = None  # the GL thread (module docstring)
        self._thread_pid: int | None = None

    def _submit(self, fn, *args) -> Future:
        """Run ``fn(*args)`` on this renderer's GL thread (started on first use, in the
        process that renders), or at once on this thread without one."""
        if not _own_gl_thread():
            return _Done(fn, *args)
        _check_gl_process()
        if self._thread is None or self._thread_pid != os.getpid():
            self._thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix="wiregrasp-gl")
            self._thread_pid = os.getpid()
        return self._thread.submit(fn, *args)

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
        self._submit(self._upload_texture, tex_id).result()

    def _upload_texture(self, tex_id: int) -> None:
        self._current()
        mujoco.mjr_uploadTexture(self.model, self._con, tex_id)

    def render(self, data: mujoco.MjData, segmentation: bool = True):
        """``(rgb (H, W, 3) uint8, geom_ids (H, W) int32 or None, depth (H, W) float32)``; geom
        id -1 is background; depth is the distance along the optical axis in metres (the far
        plane where no geom is).  ``last_timings``: the seconds of the colour pass (with the
        scene's update and the depth read-back) and of the id pass."""
        return self.render_async(data, segmentation).result()

    def render_async(self, data: mujoco.MjData, segmentation: bool = True) -> Future:
        """:meth:`render` on the GL thread: a future of its ``(rgb, geom_ids, depth)``.  ``data``
        (and the model) must not change until the future is done."""
        return self._submit(self._render, data, segmentation)

    def _render(self, data: mujoco.MjData, segmentation: bool):
        t0 = time.perf_counter()
        self._update_scene(data, shadows=True)
        mujoco.mjr_render(self._rect, self._scn, self._con)
        mujoco.mjr_readPixels(self._rgb, self._depth, self._rect, self._con)
        rgb = cv2.flip(self._rgb, 0)
        depth = self._metric_depth()
        t1 = time.perf_counter()
        ids = self._segmentation() if segmentation else None
        self.last_timings = {"colour_s": t1 - t0, "ids_s": time.perf_counter() - t1}
        return rgb, ids, depth

    def _metric_depth(self) -> np.ndarray:
        """The depth buffer just read as metres along the optical axis, row 0 at the top."""
        m = self.model
        near = np.float32(m.vis.map.znear * m.stat.extent)
        far = np.float32(m.vis.map.zfar * m.stat.extent)
        z = cv2.flip(self._depth, 0)
        z *= np.float32(1.0) - near / far
        np.subtract(np.float32(1.0), z, out=z)
        np.divide(near, z, out=z)
        return z

    def render_segmentation(self, data: mujoco.MjData) -> np.ndarray:
        """Only the geom id image (H, W) int32 (-1 background), without the RGB pass."""
        return self.render_segmentation_async(data).result()

    def render_segmentation_async(self, data: mujoco.MjData) -> Future:
        """:meth:`render_segmentation` on the GL thread: a future of the geom id image."""
        return self._submit(self._render_segmentation, data)

    def _render_segmentation(self, data: mujoco.MjData) -> np.ndarray:
        t0 = time.perf_counter()
        self._update_scene(data, shadows=False)  # the id pass draws no shadows
        ids = self._segmentation()
        self.last_timings = {"colour_s": 0.0, "ids_s": time.perf_counter() - t0}
        return ids

    def _update_scene(self, data: mujoco.MjData, shadows: bool) -> None:
        """The scene of ``data``, without the geoms that cannot change a pixel of this pass
        (with ``shadows``: of the colour pass, whose shadows reach farther than the geoms)."""
        self._current()
        m = self.model
        hidden, slabs = self._culled(data, shadows) if self.cull else (_NONE, {})
        saved = m.geom_group[hidden].copy()
        m.geom_group[hidden] = self._hide_group  # for this update only
        headlight = m.vis.headlight
        active = headlight.active
        if self.cull and not (np.any(headlight.ambient) or np.any(headlight.diffuse)
                              or np.any(headlight.specular)):
            headlight.active = 0  # a black headlight adds exactly nothing to any colour
        try:
            mujoco.mjv_updateScene(m, data, self._opt, self._pert, self._cam,
                                   mujoco.mjtCatBit.mjCAT_ALL, self._scn)
        finally:
            m.geom_group[hidden] = saved
            headlight.active = active
        if self.cull and not self._camera_checked:
            self._camera_checked = True
            if not self._frustum_as_drawn(data):
                self.cull = False  # the culling's frustum is not the one drawn: keep all
                self._update_scene(data, shadows)
                return
        if slabs:
            self._draw_slabs(slabs)

    def _culled(self, data: mujoco.MjData, shadows: bool
                ) -> tuple[np.ndarray, dict[int, tuple[int, int]]]:
        on = shadows and bool(self._scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW])
        return self._culler.hidden(data, self._opt, on)

    def hidden_geoms(self, data: mujoco.MjData, shadows: bool = True) -> np.ndarray:
        """Ids of the geoms this renderer shows that cannot change a pixel of its image in
        state ``data`` (with ``shadows``: of the colour pass, whose shadows reach farther)."""
        return self._culled(data, shadows)[0]

    def _draw_slabs(self, slabs: dict[int, tuple[int, int]]) -> None:
        """Point the scene's large mesh geoms at the display lists of the slabs they need."""
        gl = self._gl_api()
        if gl is None:
            return
        base = self._con.baseMesh
        geoms = self._scn.geoms
        for k in range(self._scn.ngeom):
            geom = geoms[k]
            if geom.objtype != mujoco.mjtObj.mjOBJ_GEOM or geom.objid not in slabs:
                continue
            pieces = self._culler.pieces[geom.objid]
            if geom.type != _G.mjGEOM_MESH or geom.dataid != 2 * pieces.mesh_id:
                continue  # not the mesh's own list (e.g. its convex hull is shown)
            window = self._slab_list(gl, pieces, *slabs[geom.objid])
            if window is not None and window > base:  # mjr_render calls list baseMesh + dataid
                geom.dataid = window - base

    def _slab_list(self, gl, pieces: _MeshPieces, first: int, last: int) -> int | None:
        """The display list of slabs ``first``..``last`` (widened to whole pairs of slabs, so
        that successive frames share lists) of a mesh, compiled when they are asked for the
        second time (a list costs more to compile than it saves in one frame; a frame of a
        data set rarely repeats one, a loop's next frame mostly does); None: draw it whole.
        The least recently used lists are freed beyond ``SLAB_LIST_FACES`` faces."""
        first, last = first - first % 2, last + 1 - last % 2
        key = (pieces.mesh_id, first, last)
        cache = self._slab_lists
        if key in cache:
            cache.move_to_end(key)
            return cache[key][0]
        if key not in self._slab_asked:
            self._slab_asked[key] = None
            while len(self._slab_asked) > 512:
                self._slab_asked.popitem(last=False)
            return None
        vert, normal, tex = pieces.arrays(first, last)
        cache[key] = (_compile_triangles(gl, vert, normal, tex), len(vert) // 3)
        while len(cache) > 1 and sum(n for _, n in cache.values()) > SLAB_LIST_FACES:
            lst, _ = cache.pop(next(iter(cache)))
            gl.glDeleteLists(lst, 1)
        return cache[key][0]

    def _gl_api(self):
        """PyOpenGL's GL module (MuJoCo's dependency), or None: the meshes are drawn whole."""
        if self._gl_module is None:
            try:
                from OpenGL import GL  # after the context is made: PyOpenGL picks its platform
            except ImportError:
                GL = False
            self._gl_module = GL
        return self._gl_module or None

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
        n = self._scn.ngeom
        lut = np.full(n + 1, -1, dtype=np.int32)  # segment id + 1 (0: nothing) -> geom id
        geoms = self._scn.geoms
        for k in range(n):
            g = geoms[k]
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut[g.segid + 1] = g.objid
        red, green, blue = cv2.split(self._ids)
        if n < 256 and not (cv2.countNonZero(green) or cv2.countNonZero(blue)):
            # the ids fit the red channel: one table lookup
            return cv2.LUT(cv2.flip(red, 0), lut[np.minimum(np.arange(256), n)])
        ids = np.flipud(self._ids).astype(np.int32)
        segid = ids[..., 0] | (ids[..., 1] << 8) | (ids[..., 2] << 16)
        return lut[np.clip(segid, 0, n)]

    def close(self) -> None:
        here = os.getpid()
        if self._gl is not None and self._pid == here:  # a forked copy only forgets it
            self._submit(self._free).result()  # on the thread that holds the context
        if self._thread is not None and self._thread_pid == here:
            self._thread.shutdown(wait=True)
        self._thread = None
        self._gl = None
        self._slab_lists.clear()  # they lived in that context

    def _free(self) -> None:
        self._gl.make_current()
        self._con.free()
        self._gl.free()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass
