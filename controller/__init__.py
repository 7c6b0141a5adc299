"""wiregrasp's controller: the arm's Pinocchio model (``arm``), the servo maths (``servo``,
``ik``), the line tracker (``tracking``), the grasp state machine (``grasp``) and the closed
loop over the env (``loop``): the control core. ``controller.app`` is the application built on
it (the ``wiregrasp`` command); the core never imports it.

Importing ``controller`` selects headless EGL rendering (``MUJOCO_GL=egl``) unless the user
chose a backend already, as ``import sim`` does: ``controller.arm`` imports ``mujoco``, and the
backend must be chosen before that.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
