"""The stage seconds the env and the frame maker record for ``wiregrasp bench --only loop``."""

import gymnasium as gym
import numpy as np
import pytest

import sim
from controller.app import bench
from controller.app.episodes import EpisodeRunner, SourceSpec, episode_tasks

ENV_STAGES = {"physics_s", "colour_s", "ids_s", "sky_s", "sensor_s", "camera_s", "labels_s",
              "render_wait_s"}


@pytest.mark.parametrize("images", [True, False])
def test_env_records_the_stages_of_a_step(images):
    env = gym.make(sim.ENV_ID).unwrapped
    try:
        obs, info = env.reset(seed=3, options={"images": images})
        obs, *_, info = env.step(np.zeros(env.action_space.shape, np.float32))
        t = env.last_timings
        assert set(t) == ENV_STAGES
        assert all(v >= 0 for v in t.values())
        assert t["ids_s"] > 0 and t["physics_s"] > 0
        assert (t["colour_s"] > 0) == images and (t["sensor_s"] > 0) == images
        assert t["camera_s"] >= t["colour_s"] + t["ids_s"]  # the sky is computed meanwhile
        assert t["camera_s"] >= t["sky_s"] + t["render_wait_s"]
        assert "last_timings" not in info and set(obs) == {"image", "qpos", "qvel", "range"}
    finally:
        env.close()


def test_loop_bench_times_every_stage():
    runner = EpisodeRunner()
    try:
        task = episode_tasks(1, 1000, SourceSpec("oracle"))[0]
        row, steps = bench._play_timed(runner, task, images=False)
    finally:
        runner.close()
    assert steps and float(row["sim_time_s"]) == pytest.approx(len(steps) / 20, abs=0.06)
    for st in steps:
        assert set(st) == set(bench.STAGES) and all(v >= 0 for v in st.values())
        assert st["env_step"] >= st["physics"] + st["ids"]
    loop = {"oracle": {"steps": len(steps), "stages_ms": {k: 1.0 for k in bench.STAGES}}}
    table = bench.stage_table(loop)
    assert all(k in table for k in bench.STAGES) and "oracle: " in table
