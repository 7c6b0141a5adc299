"""wiregrasp's simulation: the MuJoCo scene, randomisation, labels, data sets and the env.

Importing ``sim`` selects headless EGL rendering (``MUJOCO_GL=egl``) unless the user chose a
backend already; it must happen before ``mujoco`` is first imported.  It also registers the
grasping env with Gymnasium under :data:`ENV_ID`.

Attributes
----------
ENV_ID : str
    ``"wiregrasp/GroundWireGrasp-v2"``, the Gymnasium id of the grasping env
    (:class:`sim.env.GroundWireGraspEnv`): ``gymnasium.make(sim.ENV_ID)`` makes one, and
    ``gymnasium.make_vec`` several.  The version changes when the world does.

Examples
--------
>>> import gymnasium as gym, numpy as np, sim
>>> sim.ENV_ID
'wiregrasp/GroundWireGrasp-v2'
>>> env = gym.make(sim.ENV_ID)
>>> obs, info = env.reset(seed=0, options={"images": False})   # no camera image: quicker
>>> sorted(obs), obs["image"].shape
(['image', 'qpos', 'qvel', 'range'], (240, 320, 3))
>>> obs, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape,
...                                                              np.float32))
>>> bool(np.isfinite(reward)), terminated, truncated
(True, False, False)
>>> env.close()
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as _gym  # noqa: E402

from .dataset import WORLD_VERSION  # noqa: E402

#: The env's id, its version the world's (Gymnasium's convention: a changed env is a new -vN).
ENV_ID = f"wiregrasp/GroundWireGrasp-v{WORLD_VERSION}"
if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="sim.env:GroundWireGraspEnv",
                  max_episode_steps=None)
