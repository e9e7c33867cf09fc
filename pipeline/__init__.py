"""dexcopilot: a shared-autonomy data engine for dexterous arm-hand VLA policies, in simulation."""

import os
import signal
import sys

# Headless offscreen rendering: MuJoCo reads this when it is first imported, so set it here,
# before any module of the package imports mujoco. Override with MUJOCO_GL=osmesa.
os.environ.setdefault("MUJOCO_GL", "egl")

# pipeline.parallel sets this to the stage's pid before it starts worker processes (local pool, Dask
# LocalCluster); they inherit it.
STAGE_PID_VAR = "DEXCOPILOT_STAGE_PID"
PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent() -> None:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux; elsewhere nothing)."""
    if sys.platform == "linux":
        import ctypes

        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def _die_with_the_stage() -> None:
    """In a worker process of the stage named by STAGE_PID_VAR: `die_with_parent` as the worker's first
    act; if the stage is already gone, exit. A spawned worker re-imports the stage's modules before
    pipeline.parallel's initializer runs (seconds on a loaded machine), and a `kill -9` of the stage in
    that time must not leave it behind. A process whose parent is another (a worker's own child) while
    the stage lives is left alone."""
    stage = os.environ.get(STAGE_PID_VAR)
    if sys.platform != "linux" or not stage:
        return
    if stage == str(os.getppid()):
        die_with_parent()
    if not os.path.exists(f"/proc/{stage}"):  # the stage died before (or as) prctl took effect
        os._exit(1)


_die_with_the_stage()
