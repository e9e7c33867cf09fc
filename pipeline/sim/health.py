"""Physics health: MuJoCo's warning counters, read after every tick.

MuJoCo resets the state after a "bad qacc" warning and carries on, so an episode that hit one went on
from a teleported state. Every episode that hit any of these is `unstable`: collections leave it out
of their datasets and evaluations count it as a failure (the trial count stays fixed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco

WARNINGS: dict[str, int] = {
    "bad_qacc": int(mujoco.mjtWarning.mjWARN_BADQACC),  # NaN/Inf/huge acceleration: the state was reset
    "bad_qvel": int(mujoco.mjtWarning.mjWARN_BADQVEL),
    "bad_qpos": int(mujoco.mjtWarning.mjWARN_BADQPOS),
    "bad_ctrl": int(mujoco.mjtWarning.mjWARN_BADCTRL),
    "contact_full": int(mujoco.mjtWarning.mjWARN_CONTACTFULL),  # contacts were dropped
    "constraint_full": int(mujoco.mjtWarning.mjWARN_CNSTRFULL),  # constraints were dropped
}


@dataclass
class PhysicsHealth:
    """Warning counts of one episode and, for each kind, when it first happened and MuJoCo's info
    about it (for bad_qacc: the degree of freedom)."""

    counts: dict[str, int] = field(default_factory=dict)
    first: dict[str, tuple[float, int]] = field(default_factory=dict)

    @property
    def unstable(self) -> bool:
        return any(self.counts.values())

    def update(self, model: mujoco.MjModel, data: mujoco.MjData, time_s: float) -> None:
        for name, code in WARNINGS.items():
            n = int(data.warning[code].number)
            if n and name not in self.first:
                self.first[name] = (round(time_s, 4), int(data.warning[code].lastinfo))
            if n:
                self.counts[name] = n

    def reason(self) -> str:
        """E.g. "sim_unstable: bad_qacc x1 (first at 1.367 s, info 10)"; "" when healthy."""
        parts = [f"{k} x{n} (first at {self.first[k][0]} s, info {self.first[k][1]})" for k, n in sorted(self.counts.items())]
        return "sim_unstable: " + "; ".join(parts) if parts else ""

    def as_dict(self) -> dict[str, Any]:
        return {"unstable": self.unstable, "warnings": dict(sorted(self.counts.items())), "reason": self.reason()}
