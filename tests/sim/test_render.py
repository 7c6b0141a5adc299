"""The renderer's culling leaves every pixel as it was: the separating-axis test against
sampled points, and renders with and without culling (geoms left out, the wire's mesh drawn
in slabs) compared byte for byte."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import sim
from sim.config import frame_rng
from sim.render import (
    _SWEEP_M,
    _frustum_axes,
    _frustum_corners,
    _separated_boxes,
    _sphere_separated,
    separated,
)


def _rotation(rng):
    q = rng.normal(size=4)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q / np.linalg.norm(q))
    return R.reshape(3, 3)


def _inside(corners, points, margin):
    """Which ``points`` lie inside the frustum with ``corners`` (its faces moved out by
    ``margin``)."""
    centre = corners.mean(axis=0)
    inside = np.ones(len(points), bool)
    near, far = corners[:4], corners[4:]
    faces = [(near[0], near[1], near[2]), (far[0], far[2], far[1])] + [
        (near[k], far[k], far[(k + 1) % 4]) for k in range(4)]
    for a, b, c in faces:
        n = np.cross(b - a, c - a)
        n /= np.linalg.norm(n)
        if n @ (centre - a) < 0:
            n = -n
        inside &= (points - a) @ n >= -margin
    return inside


def _random_boxes(rng, far_max, spread, half_range, g):
    """A random frustum (far plane up to ``far_max``), ``g`` boxes about the origin (centres
    ``spread`` apart, half-sizes in ``half_range``) and a unit sweep direction."""
    corners = _frustum_corners(rng.normal(size=3), _rotation(rng), rng.uniform(20, 90),
                               rng.uniform(0.01, 0.5), rng.uniform(1, far_max),
                               rng.uniform(0.5, 2))
    centre = rng.normal(size=(g, 3)) * spread
    R = np.stack([_rotation(rng) for _ in range(g)])
    half = rng.uniform(*half_range, size=(g, 3))
    sweep = rng.normal(size=3)
    return corners, centre, R, half, sweep / np.linalg.norm(sweep)


def test_separated_boxes_have_no_point_in_the_frustum():
    """Whatever the test calls separated has no sampled point (of the box, or of the region it
    sweeps) within the margin of the frustum; and it does call boxes separated."""
    rng = np.random.default_rng(0)
    called = 0
    for _ in range(200):
        corners, centre, R, half, sweep = _random_boxes(rng, 6, 4, (0.01, 1.5), 30)
        for sweeps in ((), (sweep,)):
            sep = separated(corners, centre, R, half, sweeps, 0.05, 0.05)
            called += sep.sum()
            for k in np.flatnonzero(sep):
                local = rng.uniform(-1, 1, size=(400, 3)) * half[k]
                local[:8] = half[k] * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1)
                                                for z in (-1, 1)])
                pts = centre[k] + local @ R[k].T
                if sweeps:  # along the sweep, out past the far plane
                    t = rng.uniform(0, 1, size=(len(pts), 1)) ** 3 * 0.01 * _SWEEP_M
                    pts = np.concatenate([pts, pts + t * sweep])
                assert not _inside(corners, pts, 0.0).any()
    assert called > 1000


def test_the_sphere_pretest_gives_the_full_tests_answer():
    """The bounding-sphere pre-test only spares the full test boxes it would call separated:
    the answers are the same box for box, near the view and far from it, with and without
    sweeps; and the pre-test does spare most of a scene's far boxes."""
    rng = np.random.default_rng(1)
    spared = total = 0
    for _ in range(300):
        corners, centre, R, half, s = _random_boxes(rng, 60, rng.uniform(1, 30), (0.001, 2.0), 40)
        for sweeps in ((), (s,)):
            full = _separated_boxes(corners, _frustum_axes(corners), centre, R, half, sweeps,
                                    0.02, 0.05)
            np.testing.assert_array_equal(separated(corners, centre, R, half, sweeps, 0.02,
                                                    0.05), full)
            radius = np.sqrt((half * half).sum(axis=1))
            sure = _sphere_separated(corners, _frustum_axes(corners)[0], centre, radius,
                                     sweeps, 0.02, 0.05)
            spared += sure.sum()
            total += full.sum()
    assert spared > total / 2


def test_a_box_across_the_frustum_is_kept():
    corners = _frustum_corners(np.zeros(3), np.eye(3), 60.0, 0.01, 10.0, 4 / 3)
    # a thin plate crossing the view 1 m ahead, far wider than the view
    sep = separated(corners, np.array([[0.0, 0.0, -1.0]]), np.eye(3)[None],
                    np.array([[50.0, 50.0, 0.001]]))
    assert not sep.any()
    # the same plate behind the camera, and a box whose shadow (swept down) misses the view
    sep = separated(corners, np.array([[0.0, 0.0, 1.0], [0.0, 5.0, -1.0]]),
                    np.stack([np.eye(3)] * 2), np.array([[50.0, 50.0, 0.001], [0.1] * 3]),
                    (np.array([0.0, 1.0, 0.0]),), 0.02, 0.05)
    assert sep.all()


def _render_both(renderer, data):
    renderer.cull = False
    full = renderer.render(data)
    renderer.cull = True
    hidden = renderer.hidden_geoms(data)
    culled = renderer.render(data)
    return full, culled, hidden


@pytest.mark.parametrize("set_name", ["A", "B"])
def test_culling_leaves_frames_unchanged(maker, set_name):
    """Frames rendered with the geoms left out are the frames of the full scene, colour and
    geom ids alike, while the culling does leave geoms out."""
    left_out = 0
    for i in range(12):
        maker._pose_scene(maker.sample(frame_rng(77, set_name, i), set_name))
        (rgb, seg, z), (rgb_c, seg_c, z_c), hidden = _render_both(maker.renderer,
                                                                    maker.scene.data)
        assert np.array_equal(rgb, rgb_c) and np.array_equal(seg, seg_c), i
        assert np.array_equal(z, z_c), i
        left_out += len(hidden)
    assert maker.renderer.cull  # the frustum check found the drawn camera as assumed
    assert left_out > 12 * 10


def test_culling_leaves_env_frames_unchanged():
    """In the env (the camera below the wire, looking up) the ground and the far scenery are
    left out, and the frames are the same."""
    env = gym.make(sim.ENV_ID).unwrapped
    try:
        env.reset(seed=1000)
        fm = env._maker
        ground = mujoco.mj_name2id(fm.scene.model, mujoco.mjtObj.mjOBJ_GEOM, "ground")
        rng = np.random.default_rng(1)
        for _ in range(6):
            env.step(rng.uniform(-0.5, 0.5, env.action_space.shape).astype(np.float32))
            (rgb, seg, z), (rgb_c, seg_c, z_c), hidden = _render_both(fm.renderer,
                                                                        fm.scene.data)
            assert np.array_equal(rgb, rgb_c) and np.array_equal(seg, seg_c)
            assert np.array_equal(z, z_c)
            assert ground in hidden
        # the wire's strands were drawn from the slabs in view only
        assert fm.renderer._slab_lists and fm.renderer._culler.pieces
    finally:
        env.close()


def test_frames_drawn_on_the_gl_thread_are_those_drawn_inline(monkeypatch):
    """The renderer draws on a thread of its own (so the sky is computed meanwhile); a frame
    made that way is byte for byte the frame drawn on the caller's thread, and the drawing
    does run on the other thread."""
    import threading

    from sim import render
    from sim.frames import FrameMaker

    def frames(threaded):
        monkeypatch.setattr(render, "_own_gl_thread", lambda: threaded)
        fm = FrameMaker()
        try:
            out = []
            for i in range(3):
                cfg = fm.sample(frame_rng(5, "A", i), "A")
                out.append(fm.make(cfg))
            names = set()
            fm.renderer._submit(lambda: names.add(threading.current_thread().name)).result()
            return out, names
        finally:
            fm.close()

    inline, inline_names = frames(False)
    threaded, threaded_names = frames(True)
    assert inline_names == {threading.current_thread().name}
    assert threaded_names and threaded_names != inline_names
    for a, b in zip(inline, threaded, strict=True):
        assert np.array_equal(a.image, b.image) and np.array_equal(a.mask, b.mask)
        assert a.labels == b.labels
