"""The closed loop with the oracle's features: the arm finds, aligns, approaches and grasps."""

import gymnasium as gym
import pytest

import sim
from controller.arm import ArmModel
from controller.grasp import GraspState
from controller.loop import run_episode


@pytest.fixture(scope="module")
def env():
    e = gym.make(sim.ENV_ID).unwrapped
    yield e
    e.close()


@pytest.fixture(scope="module")
def episodes(env):
    arm = ArmModel()
    return [run_episode(env, seed, arm=arm) for seed in (100, 102, 103, 104)]


def test_oracle_servo_grasps(episodes):
    # Measured 7 of 8 over seeds 100-107 (README); at least 3 of these 4 must hold the grasp.
    assert sum(e.success for e in episodes) >= 3, [(e.seed, e.reason) for e in episodes]
    for e in episodes:
        if e.success:
            assert e.time_s < 20 and e.final["seat_mm"] <= 3.0 and e.final["seat_deg"] <= 3.0


def test_transitions_are_logged_with_reasons(episodes):
    e = next(e for e in episodes if e.success)
    states = [t.target for t in e.transitions]
    assert states[:3] == [GraspState.APPROACH, GraspState.CLOSE, GraspState.VERIFY]
    assert all(t.reason for t in e.transitions)
    assert e.steps and {"state", "lambda_px", "true_lambda_px"} <= set(e.steps[0])


def test_same_seed_same_episode(env, episodes):
    again = run_episode(env, episodes[0].seed)
    assert again.steps == episodes[0].steps and again.reason == episodes[0].reason
