"""Contact queries on MjData: which bodies touch a body."""

from __future__ import annotations

import mujoco


def touching_bodies(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> set[int]:
    """Ids of the bodies in contact with `body`."""
    out: set[int] = set()
    n = data.ncon
    if n == 0:
        return out
    for b1, b2 in model.geom_bodyid[data.contact.geom[:n]].tolist():
        if b1 == body:
            out.add(b2)
        elif b2 == body:
            out.add(b1)
    return out
