"""wiregrasp's data: the robot's MJCF, the viewing scene, the robot's camera-frame self mask and
the bundled detector models. Data only; this file says where the files are.

The files ship inside the package and are found with :mod:`importlib.resources`, so an
editable install, a wheel and a zip import all find them (a file inside a zip is extracted to
a temporary file for as long as the process runs: MuJoCo and Pinocchio read real paths).
"""

from __future__ import annotations

import atexit
import contextlib
from importlib import resources
from pathlib import Path

__all__ = ["path", "ROBOT_MJCF", "SELF_MASK", "MODELS"]

ROBOT_MJCF = "robot/arm.xml"
SELF_MASK = "robot/self_mask.png"
MODELS = "models"

_extracted = contextlib.ExitStack()
atexit.register(_extracted.close)


def path(relative: str) -> Path:
    """The filesystem path of the asset ``relative`` (for example ``"robot/arm.xml"``); it may
    not exist (a missing file is for the caller to report)."""
    ref = resources.files(__name__).joinpath(relative)
    if isinstance(ref, Path):
        return ref
    return Path(_extracted.enter_context(resources.as_file(ref)))
