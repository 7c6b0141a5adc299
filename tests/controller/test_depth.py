"""The depth the tracked sources give the controller, from the gripper's rangefinders."""

import math

import numpy as np

from controller.loop import DepthFromRange
from conventions import WIRE_RADIUS_M

NAMES = ["range"] + [f"range_fan_r{r}_{k}" for r in (0, 1) for k in range(8)]
F_PX = 207.8  # the hand-eye camera's focal length (60 degrees over 240 rows)


def readings(central: float, fan: dict[int, float]) -> dict:
    r = np.full(len(NAMES), -1.0)
    r[0] = central
    for k, v in fan.items():
        r[1 + k] = v
    return {"range": r.astype(np.float32)}


def test_a_broken_strand_only_the_fan_sees_is_not_the_wire():
    # seed 31024 of set A, as the gripper came to the seat: the central beam and three fan
    # beams on the wire (98 to 103 mm), one fan beam on a broken strand hanging off it (85 mm)
    obs = readings(0.098, {4: 0.103, 5: 0.102, 12: 0.102, 13: 0.085})
    depth = DepthFromRange(NAMES, F_PX)
    assert math.isclose(depth(obs, (0.0, 0.5)), 0.098 + WIRE_RADIUS_M, abs_tol=1e-6)
    # without a line through the centre the nearest hit counts, as before: the safe side
    assert math.isclose(depth(obs, None), 0.085 + WIRE_RADIUS_M, abs_tol=1e-6)
    assert math.isclose(depth(obs, (0.0, 40.0)), 0.085 + WIRE_RADIUS_M, abs_tol=1e-6)


def test_hits_on_the_wire_alone_give_the_nearest():
    obs = readings(0.100, {4: 0.104, 5: 0.106, 12: 0.105})
    want = 0.100 + WIRE_RADIUS_M
    for line in (None, (0.0, 0.0), (20.0, 3.0)):
        assert math.isclose(DepthFromRange(NAMES, F_PX)(obs, line), want, abs_tol=1e-6)


def test_a_thing_in_front_of_the_wire_on_the_axis_is_kept():
    # the central beam itself meets a nearer thing: its group is the nearer one
    obs = readings(0.080, {4: 0.081, 5: 0.104, 12: 0.105})
    assert math.isclose(DepthFromRange(NAMES, F_PX)(obs, (0.0, 0.0)), 0.080 + WIRE_RADIUS_M,
                        abs_tol=1e-6)


def test_no_hit_is_nan_and_far_or_near_readings_are_ignored():
    depth = DepthFromRange(NAMES, F_PX)
    assert math.isnan(depth(readings(-1.0, {}), (0.0, 0.0)))
    assert math.isnan(depth(readings(5.0, {3: 0.01}), (0.0, 0.0)))
    # no central beam in the model: the nearest of the fan
    fan_only = DepthFromRange(NAMES[1:], F_PX)
    obs = {"range": np.array([0.085, -1, -1, 0.103] + [-1] * 12, np.float32)}
    assert math.isclose(fan_only(obs, (0.0, 0.0)), 0.085 + WIRE_RADIUS_M, abs_tol=1e-6)
