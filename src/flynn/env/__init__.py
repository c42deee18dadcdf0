"""The MuJoCo arena, the robot's senses and the navigation Gymnasium environment.

Rendering is headless: MUJOCO_GL defaults to EGL (Mesa's llvmpipe on a CPU-only machine) and
must be chosen before mujoco is first imported, so it is set here.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
