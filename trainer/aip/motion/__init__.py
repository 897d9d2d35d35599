"""Motion data of the boxer: import (BVH, DeepMimic), retargeting, clips, datasets, reports."""

import os

# MuJoCo picks its GL backend when first imported: offscreen software rendering (Mesa EGL) unless
# the user chose another (MUJOCO_GL=osmesa or glfw).
os.environ.setdefault("MUJOCO_GL", "egl")
