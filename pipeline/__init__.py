"""dexcopilot: a shared-autonomy data engine for dexterous arm-hand VLA policies, in simulation."""

import os

# Headless offscreen rendering: MuJoCo reads this when it is first imported, so set it here,
# before any module of the package imports mujoco. Override with MUJOCO_GL=osmesa.
os.environ.setdefault("MUJOCO_GL", "egl")
