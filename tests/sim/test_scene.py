"""The scene: it builds, every variant steps without MuJoCo warnings, labels agree with masks."""

import mujoco
import numpy as np
import pytest

from sim.config import frame_rng
from sim.labels import MIN_VISIBLE_PX
from sim.scene import HIDDEN_GROUP


def _mask_line(mask):
    """θ and λ of the principal axis of the mask's pixels (a least-squares centre line)."""
    v, u = np.nonzero(mask > 127)
    pts = np.stack([u, v], 1).astype(float)
    c = pts.mean(0)
    _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
    du, dv = vt[0]
    if dv < 0:
        du, dv = -du, -dv
    theta = np.degrees(np.arctan2(-du, dv))
    cu, cv = (mask.shape[1] - 1) / 2, (mask.shape[0] - 1) / 2
    u_star = c[0] + (cv - c[1]) * du / dv
    return theta, cu - u_star


def _clean_cfg(maker, set_name, i):
    cfg = maker.sample(frame_rng(31, set_name, i), set_name)
    cfg.obstacle = "none"
    cfg.tower_offset_m = 150.0  # mid-span: no clamp or damper of a tower near the look point
    cfg.broken_strand = False
    cfg.has_wire_intended = True
    cfg.away_yaw_deg = 0.0
    cfg.target_lambda_px = float(np.clip(cfg.target_lambda_px, -30, 90))  # clear of the clamp
    cfg.target_theta_deg = float(np.clip(cfg.target_theta_deg, -45, 45))
    cfg.tilt_deg = float(np.clip(cfg.tilt_deg, -10, 10))
    return cfg


@pytest.mark.parametrize("set_name", ["A", "B"])
def test_labels_agree_with_masks(maker, set_name):
    checked = 0
    for i in range(10):
        f = maker.make(_clean_cfg(maker, set_name, i))
        row = f.mask[f.mask.shape[0] // 2]
        if not f.labels["has_wire"] or not row.any():
            continue
        theta, lam = _mask_line(f.mask)
        assert abs(theta - f.labels["theta_deg"]) <= 1.0, (i, theta, f.labels)
        assert abs(lam - f.labels["lambda_px"]) <= 2.0, (i, lam, f.labels)
        assert 8 <= f.labels["wire_width_px"] <= 40
        checked += 1
    assert checked >= 6


def test_frames_are_deterministic_and_varied(maker):
    a = maker.make(maker.sample(frame_rng(5, "A", 3), "A"))
    b = maker.make(maker.sample(frame_rng(5, "A", 3), "A"))
    c = maker.make(maker.sample(frame_rng(5, "A", 4), "A"))
    assert np.array_equal(a.image, b.image) and a.labels == b.labels
    assert not np.array_equal(a.image, c.image)


def test_rangefinders_read_what_is_drawn_and_not_what_is_hidden(maker):
    """A geom on the central beam 5 cm ahead is read when it is shown and not when it is hidden
    (world 1 read the hidden lattices of the tower families not drawn)."""
    maker.make(_clean_cfg(maker, "A", 0))
    sc = maker.scene
    m, d = sc.model, sc.data
    before = sc.rangefinder_readings()
    g = int(sc.yoke_geoms[0, 0])
    saved = m.geom_pos[g].copy(), m.geom_size[g].copy(), int(m.geom_group[g])
    try:
        site = m.sensor_objid[sc.range_sensor]
        ahead = d.site_xpos[site] + 0.05 * d.site_xmat[site][2::3]
        b = m.geom_bodyid[g]
        m.geom_pos[g] = d.xmat[b].reshape(3, 3).T @ (ahead - d.xpos[b])
        m.geom_size[g] = [0.01, 0.01, 0.0]
        m.geom_group[g] = HIDDEN_GROUP
        mujoco.mj_kinematics(m, d)
        hidden = sc.rangefinder_readings()
        m.geom_group[g] = 2
        shown = sc.rangefinder_readings()
    finally:
        m.geom_pos[g], m.geom_size[g], m.geom_group[g] = saved
        mujoco.mj_kinematics(m, d)
    assert before[0] == -1.0 or before[0] > 0.05  # nothing nearer than the geom
    assert hidden[0] == before[0] and np.array_equal(hidden[1], before[1])
    assert 0.03 < shown[0] < 0.05


def test_a_vibrating_wires_labels_and_mask_follow_it(maker):
    cfg = _clean_cfg(maker, "A", 1)
    cfg.tilt_deg = 30.0  # its vertical motion shows across the image
    rest = maker.make(cfg)
    cfg.vibration_hz, cfg.vibration_amplitude_mm, cfg.vibration_phase_deg = 30.0, 8.0, 90.0
    up = maker.make(cfg)  # 8 mm above its rest now, at the top of its swing
    assert up.labels["wire_offset_mm"] == 8.0 and abs(up.labels["wire_speed_mps"]) < 1e-6
    _, lam = _mask_line(up.mask)
    assert abs(lam - up.labels["lambda_px"]) <= 2.0
    assert abs(up.labels["lambda_px"] - rest.labels["lambda_px"]) > 3.0
    assert rest.labels["wire_offset_mm"] == 0.0


def test_no_wire_frames_carry_the_sentinel(maker):
    cfg = maker.sample(frame_rng(8, "B", 0), "B")
    cfg.has_wire_intended = False
    cfg.away_yaw_deg = 80.0
    cfg.target_theta_deg = 0.0
    cfg.target_lambda_px = 0.0
    f = maker.make(cfg)
    assert f.labels["has_wire"] == 0
    assert f.labels["lambda_px"] == 1000 and f.labels["theta_deg"] == 0
    assert f.labels["visible_wire_px"] < MIN_VISIBLE_PX


def test_sets_differ_in_the_wire_surface(maker):
    def wire_mean(set_name):
        vals = []
        for i in range(24):
            cfg = _clean_cfg(maker, set_name, i)
            cfg.backlight = False
            f = maker.make(cfg)
            if f.mask.any():
                vals.append(f.image[f.mask > 0].mean())
        return np.mean(vals)

    # the wire's mean grey level on 24 frames of each set: 47.0 on A and 93.9 on B, standard
    # errors 6.8 and 7.4 (the frames differ in light and exposure); the difference, 46.9, has
    # an SE of 10.0, and the floor is 3 SE below it (6 frames a set, as before, left the
    # difference an SE of 15 under a floor of 20)
    assert wire_mean("B") > wire_mean("A") + 16


@pytest.mark.parametrize("obstacle", ["none", "damper", "clamp"])
@pytest.mark.parametrize("set_name", ["A", "B"])
def test_every_variant_steps_without_warnings(maker, set_name, obstacle):
    sc = maker.scene
    m, d = sc.model, sc.data
    cfg = maker.sample(frame_rng(11, set_name, 1), set_name)
    cfg.obstacle = obstacle
    maker.make(cfg)
    mujoco.mj_resetData(m, d)
    d.qpos[:] = sc.home_qpos
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for step in range(500):
        if step % 50 == 0:
            d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    assert np.all(np.isfinite(d.qpos))
