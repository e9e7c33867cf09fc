"""Task success and physics health in the PyBullet twin: the same signals, thresholds and dict
shapes as pipeline/sim/success.py and pipeline/sim/health.py, read from Bullet's state."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.crosssim.world import BulletWorld
from pipeline.sim.success import SuccessSignals, advance

TOUCH_DISTANCE_M = 1e-4  # a Bullet contact point counts as touching at this separation or less
MAX_SPEED_M_S = 20.0  # a body faster than this has blown up (nothing in a grasp moves at 2 m/s)
FLOOR_Z_M = -0.05  # an object this far under the table top fell through it


def touching_links(world: BulletWorld, body: int) -> set[int]:
    """Robot link indices (-1: base) touching `body`."""
    c = world.client
    return {p[4] for p in c.getContactPoints(bodyA=body, bodyB=world.robot) if p[8] <= TOUCH_DISTANCE_M}


@dataclass
class BulletSuccessTracker:
    """SuccessTracker's logic: grasped = the thumb and MIN_HAND_CONTACTS hand bodies touch the target."""

    world: BulletWorld
    hand_links: set[int]
    thumb_links: set[int]
    start_z: float
    dt: float
    target_region: tuple[float, float, float] | None = None
    signals: SuccessSignals = field(default_factory=SuccessSignals)

    def update(self) -> SuccessSignals:
        w = self.world
        touching = touching_links(w, w.objects[0])
        return advance(
            self.signals, bool(touching & self.thumb_links), len(touching & self.hand_links), w.object_pose(0)[0],
            lambda: float(np.linalg.norm(w.client.getBaseVelocity(w.objects[0])[0])), self.start_z, self.dt, self.target_region,
        )  # fmt: skip


@dataclass
class BulletHealth:
    """Bullet raises no warnings, so the state is checked instead: non-finite or runaway velocities
    ("bad_qvel"), non-finite positions ("bad_qpos"), an object under the table ("fell_through")."""

    counts: dict[str, int] = field(default_factory=dict)
    first: dict[str, tuple[float, int]] = field(default_factory=dict)

    @property
    def unstable(self) -> bool:
        return any(self.counts.values())

    def update(self, world: BulletWorld, time_s: float) -> None:
        c = world.client
        for k, body in enumerate([world.robot, *world.objects]):
            pos = c.getBasePositionAndOrientation(body)[0]
            lin, ang = c.getBaseVelocity(body)
            if not np.isfinite(pos).all():
                self._hit("bad_qpos", time_s, k)
            if not (np.isfinite(lin).all() and np.isfinite(ang).all()) or np.linalg.norm(lin) > MAX_SPEED_M_S:
                self._hit("bad_qvel", time_s, k)
            if k > 0 and pos[2] < FLOOR_Z_M:
                self._hit("fell_through", time_s, k)

    def _hit(self, name: str, time_s: float, body: int) -> None:
        self.counts[name] = self.counts.get(name, 0) + 1
        self.first.setdefault(name, (round(time_s, 4), body))

    def reason(self) -> str:
        """E.g. "sim_unstable: bad_qvel x3 (first at 1.2 s, info 1)" (info: 0 the robot, k the object k-1)."""
        parts = [f"{k} x{n} (first at {self.first[k][0]} s, info {self.first[k][1]})" for k, n in sorted(self.counts.items())]
        return "sim_unstable: " + "; ".join(parts) if parts else ""

    def as_dict(self) -> dict[str, Any]:
        return {"unstable": self.unstable, "warnings": dict(sorted(self.counts.items())), "reason": self.reason()}
