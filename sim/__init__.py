"""wiregrasp's simulation: the MuJoCo scene, randomisation, labels, data sets and the env.

Importing ``sim`` selects headless EGL rendering (``MUJOCO_GL=egl``) unless the user chose a
backend already; it must happen before ``mujoco`` is first imported.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as _gym  # noqa: E402

ENV_ID = "wiregrasp/GroundWireGrasp-v0"
if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="sim.env:GroundWireGraspEnv",
                  max_episode_steps=None)
