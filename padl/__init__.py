"""padl: language-directed, physics-based character animation (PADL) in MuJoCo."""

import os

# Headless machines have no window system: render offscreen through OSMesa unless
# the user chose a GL backend. Must happen before mujoco is first imported.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "osmesa"

__version__ = "0.1.0"
