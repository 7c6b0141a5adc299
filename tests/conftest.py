"""Headless rendering for every test: MUJOCO_GL must be set before mujoco is first imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
