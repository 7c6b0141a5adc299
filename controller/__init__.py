"""wiregrasp's controller: the arm's Pinocchio model, the servo law, the grasp state machine, the
closed loop and the ``wiregrasp`` command.

Importing ``controller`` selects headless EGL rendering (``MUJOCO_GL=egl``) unless the user
chose a backend already, as ``import sim`` does: ``controller.arm`` imports ``mujoco``, and the
backend must be chosen before that.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
