"""The fingertip tactile arrays from PyBullet's contact points, through the project's patch model.

Each contact point of a fingertip link carries Bullet's normal force and its two friction forces;
their sum is the force on the fingertip, its opposite the force the fingertip applies, and the
contact point is the midpoint between the two surfaces (as MuJoCo's). From there on it is
pipeline/sim/tactile.py's model: the same pads, the same on-pad test, the same Gaussian patches, the
same slip (the force-weighted tangential speed between fingertip and the touched body).
"""

from __future__ import annotations

import numpy as np

from pipeline.crosssim.world import BulletWorld
from pipeline.sim.hand import names as hand_names
from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.tactile import TactileReading, pad_bounds, pad_contact, pad_geometry, tangential_speed, taxel_map


def force_on_robot(point: tuple) -> np.ndarray:
    """(3,) N: the force on the robot at one getContactPoints(bodyA=robot, ...) point.

    PyBullet flips a contact's normal to the body asked for as A but reports the friction forces as
    its manifold stores them: the force on the manifold's first body. The robot is that first body in
    every contact it makes here: against an object (it is created before the objects, and a pair is
    ordered by creation) and against the table (a plane is always a manifold's second body). So the
    reported friction is the force on the robot (tests/crosssim/test_crosssim_grasp.py checks that a held
    object's contact forces balance its weight)."""
    return point[9] * np.asarray(point[7]) + point[10] * np.asarray(point[11]) + point[12] * np.asarray(point[13])


class BulletTactileSensor:
    """Reads every fingertip pad of the hand in a BulletWorld."""

    def __init__(self, world: BulletWorld, hand: HandSpec) -> None:
        self.world = world
        self.tips = [world.links[b] for b in hand_names(hand).tip_bodies]
        self.pads = [pad_geometry(f.segments[-1].length, f.segments[-1].radius, hand.pad) for f in hand.fingers]
        self.bounds = [pad_bounds(p) for p in self.pads]
        self.shape = (len(self.tips), hand.pad.rows, hand.pad.cols, 3)

    def read(self, raw: bool = True) -> TactileReading:
        c, robot = self.world.client, self.world.robot
        n_tips = self.shape[0]
        force = np.zeros((n_tips, 3))
        slip = np.zeros(n_tips)
        out_raw = np.zeros(self.shape, dtype=np.float32)
        velocities: dict[tuple[int, int], tuple] = {}
        for tip, link in enumerate(self.tips):
            points = [p for p in c.getContactPoints(bodyA=robot, linkIndexA=link) if p[9] > 0.0]
            if not points:
                continue
            state = c.getLinkState(robot, link, computeLinkVelocity=1, computeForwardKinematics=1)
            R, x = list(c.getMatrixFromQuaternion(state[5])), list(state[4])
            patches, num, den = [], 0.0, 0.0
            for p in points:
                pos = [(a + b) / 2 for a, b in zip(p[5], p[6])]
                normal = p[7]  # on B, pointing from B to the fingertip
                on_tip = force_on_robot(p)
                hit = pad_contact(self.bounds[tip], R, x, pos, on_tip, -1.0)
                if hit is None:
                    continue  # off the pad: the sensor does not feel it
                patches.append(hit)
                force[tip] += hit[3]
                v_tip = _point_velocity(state[0], state[6], state[7], pos)
                v_other = self._body_velocity(p[2], p[4], pos, velocities)
                num += hit[2] * tangential_speed(v_tip, v_other, normal)
                den += hit[2]
            slip[tip] = num / den if den > 0 else 0.0
            if raw and patches:
                out_raw[tip] = taxel_map(self.pads[tip], patches)
        return TactileReading(out_raw, force.astype(np.float32), slip.astype(np.float32))

    def _body_velocity(self, body: int, link: int, pos: list[float], cache: dict[tuple[int, int], tuple]) -> tuple[float, float, float]:
        c = self.world.client
        key = (body, link)
        if key not in cache:
            if link >= 0:
                s = c.getLinkState(body, link, computeLinkVelocity=1)
                cache[key] = (s[0], s[6], s[7])
            else:
                lin, ang = c.getBaseVelocity(body)
                cache[key] = (c.getBasePositionAndOrientation(body)[0], lin, ang)
        return _point_velocity(*cache[key], pos)


def _point_velocity(com, lin, ang, pos) -> tuple[float, float, float]:
    r = (pos[0] - com[0], pos[1] - com[1], pos[2] - com[2])
    return (lin[0] + ang[1] * r[2] - ang[2] * r[1], lin[1] + ang[2] * r[0] - ang[0] * r[2], lin[2] + ang[0] * r[1] - ang[1] * r[0])
