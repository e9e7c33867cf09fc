"""UR3e constants: public DH parameters, limits, masses, and the names used in the MuJoCo model."""

from __future__ import annotations

import numpy as np

# Standard DH (Universal Robots' published UR3e values): T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
DH_D = (0.15185, 0.0, 0.0, 0.13105, 0.08535, 0.0921)
DH_A = (0.0, -0.24355, -0.2132, 0.0, 0.0, 0.0)
DH_ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)

JOINTS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
JOINT_LIMIT = 2 * np.pi  # every UR3e joint: +-360 deg
# Rated joint speeds: base/shoulder/elbow 180 deg/s, wrists 360 deg/s.
JOINT_SPEED_LIMIT = (np.pi, np.pi, np.pi, 2 * np.pi, 2 * np.pi, 2 * np.pi)
JOINT_TORQUE_LIMIT = (56.0, 56.0, 28.0, 12.0, 12.0, 12.0)  # N m
LINK_MASS = (1.98, 3.4445, 1.437, 0.871, 0.805, 0.261)  # kg, from UR's published dynamics
LINK_RADIUS = (0.045, 0.045, 0.038, 0.032, 0.032, 0.032)  # capsule radii of the primitive geometry

# Position servos: stiff enough to track with gravity compensation, critically-ish damped.
SERVO_KP = (800.0, 800.0, 500.0, 150.0, 150.0, 100.0)
SERVO_KV = (80.0, 80.0, 50.0, 12.0, 12.0, 8.0)
JOINT_ARMATURE = 0.05
JOINT_DAMPING = 1.0

# The ready pose: hand palm down 22 cm above the workspace centre, fingers pointing away from the
# base, wrist links above the flange ("wrist up"), so top-down grasps never drag the wrist through
# the objects. It is also the IK's posture target, which keeps solutions in this branch.
HOME_Q = (-0.491, -1.366, 1.776, -0.41, 1.08, 1.571)

PREFIX = "ur3e/"
BASE_BODY = PREFIX + "base"
FLANGE_SITE = PREFIX + "flange"
LINK_BODIES = tuple(f"{PREFIX}link{i + 1}" for i in range(6))
JOINT_NAMES = tuple(PREFIX + j for j in JOINTS)
ACTUATOR_NAMES = tuple(PREFIX + j + "_servo" for j in JOINTS)
