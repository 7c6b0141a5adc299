"""wiregrasp's simulation: the MuJoCo scene, randomisation, labels, data sets and the env.

Importing ``sim`` selects headless EGL rendering (``MUJOCO_GL=egl``) unless the user chose a
backend already; it must happen before ``mujoco`` is first imported.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
