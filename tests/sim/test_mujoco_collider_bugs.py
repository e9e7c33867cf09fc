"""Upstream MuJoCo collider bugs that reach this project's world, pinned as strict xfails: when a
MuJoCo release fixes one, its test passes, fails as XPASS, and the workaround notes can go."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

# The cyan water bottle's body cylinder (radius 0.0342 m, half-height 0.03955 m) resting upright on the
# table plane, 89 physics steps into the world's settle after the grasp check's reset (seed of
# `grasp_check`, "cyan water bottle"): its axis is off vertical by ~1e-15.
RESTING_CYLINDER_QPOS = (0.09335948906630298, 0.025375973582609675, 0.039546917442796814,
                         0.5519664605275957, -4.703187507619525e-16, 3.053834857856806e-16, 0.8338663120984311)  # fmt: skip


@pytest.mark.xfail(strict=True, reason="MuJoCo 4.0.1 plane-cylinder collider: one contact 6.6 mm deep for an upright resting cylinder")
def test_an_upright_cylinder_resting_on_a_plane_is_not_deep_in_it() -> None:
    """Observed in the world (docs/crosssim.md, parity): the bottle's three rim contacts at 0.003 mm
    turn, for one step, into a single contact 6.645 mm deep; the impulse launches the bottle, which
    falls over before the hand moves. The same pose in a model of just a plane and the cylinder gives
    the same contact, so it is the collider, not the scene."""
    xml = """<mujoco><worldbody><geom type="plane" size="1 1 0.1"/>
      <body><freejoint/><geom type="cylinder" size="0.0342 0.03955"/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:7] = RESTING_CYLINDER_QPOS
    mujoco.mj_forward(m, d)
    depths = np.array([d.contact[i].dist for i in range(d.ncon)])
    assert d.ncon >= 3 and depths.min() > -1e-4, depths
