"""Contact queries on MjData: which geoms touch, and the force each side receives."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class Contact:
    geom1: int
    geom2: int
    pos: np.ndarray  # (3,) world, m
    normal: np.ndarray  # (3,) world, from geom1 to geom2
    force_on_geom2: np.ndarray  # (3,) world, N (geom1 pushes geom2 with this force)


def contacts(model: mujoco.MjModel, data: mujoco.MjData, indices: np.ndarray | None = None) -> Iterator[Contact]:
    """Every active contact (or those in `indices`), with its world-frame force."""
    f6 = np.zeros(6)
    idx = range(data.ncon) if indices is None else indices
    for i in idx:
        c = data.contact[i]
        if c.efc_address < 0:  # excluded or inactive contact
            continue
        mujoco.mj_contactForce(model, data, int(i), f6)
        frame = c.frame.reshape(3, 3)
        yield Contact(int(c.geom[0]), int(c.geom[1]), c.pos.copy(), frame[0].copy(), frame.T @ f6[:3])


def force_on_body_set(model: mujoco.MjModel, data: mujoco.MjData, receiver: set[int], source: set[int]) -> tuple[np.ndarray, int]:
    """Sum of world forces on bodies `receiver` from bodies `source`, and the number of contacts."""
    total, n = np.zeros(3), 0
    gb = model.geom_bodyid
    for c in contacts(model, data):
        b1, b2 = gb[c.geom1], gb[c.geom2]
        if b2 in receiver and b1 in source:
            total += c.force_on_geom2
            n += 1
        elif b1 in receiver and b2 in source:
            total -= c.force_on_geom2
            n += 1
    return total, n


def touching_bodies(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> set[int]:
    """Bodies in contact with `body`."""
    out: set[int] = set()
    gb = model.geom_bodyid
    n = data.ncon
    if n == 0:
        return out
    pairs = gb[data.contact.geom[:n]]
    for b1, b2 in pairs:
        if b1 == body:
            out.add(int(b2))
        elif b2 == body:
            out.add(int(b1))
    return out
