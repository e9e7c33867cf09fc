"""The wrist camera sees what a grasping policy decides on: over the last 20 cm of handheld approaches
to a top-down pre-grasp in clutter, the target object stays in view and comes to the image centre,
between the thumb and the fingers, for both hand models (docs/sim.md, "The wrist camera").

The approaches are the simulated handheld operator's, drawn from hand_demos' operator ranges (tilt
0-45 deg from vertical, any azimuth) and started 20 cm out (the operator's default is 10 cm), plus
one vertical approach per scene. Positions are the projection of the target's centre through
MuJoCo's camera (pose from data.cam_xpos / cam_xmat, vertical field fovy) in normalised image
coordinates: 0 at the centre, +-1 at the edges; "off-centre" is the larger of |x| and |y|.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace as replace_fields

import numpy as np
import pytest

from pipeline.config import SimConfig, replace
from pipeline.sim.cameras import SegmentationRig, project
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import WRIST_CAMERA
from pipeline.sim.views import check_operator, clutter_objects, handheld_approach
from pipeline.sim.world import object_body_name

SEEDS = range(4)
# Tolerances, as fractions of the image's half-size (|x| and |y| <= tol: inside the central box).
PREGRASP_TOL = 0.6  # where the policy decides to close: within the central 60 % of the image
LAST_10CM_TOL = 0.9  # the last 10 cm (the approach the operator makes by default): in view, off the edge
LAST_20CM_INSIDE = 0.85  # share of the ticks over the last 20 cm with the centre inside the image
LAST_20CM_MEDIAN = 0.6  # median off-centre over the last 20 cm
# Share of the pixels showing the target at the pre-grasp, occlusion (by the hand, by a distractor) included:
MIN_COVERAGE = 0.015  # ~180 px of the 96 x 128 image, a 13 x 13 patch
MEDIAN_COVERAGE = 0.05


@dataclass
class Approach:
    tilt_deg: float
    distance_m: np.ndarray  # (T,) hand to its pre-grasp, every approach tick and the arrival tick
    off_centre: np.ndarray  # (T,) max(|x|, |y|) of the target's centre; inf where it is behind the camera
    coverage: float  # share of the (96, 128) wrist image showing the target at the pre-grasp
    between: float  # at the pre-grasp, where the target's centre falls along the image line from the
    # thumb tip (0) to the mean of the other fingertips (1)


def run_approaches(catalog, hand: str, seeds=SEEDS) -> list[Approach]:
    sim = replace(SimConfig(), hand=hand, tactile=False)  # the params' 96 x 128 image
    env = DexEnv(sim, catalog, EnvOptions(mode="handheld", scene="clutter"))
    out = []
    try:
        for seed in seeds:
            sampled = check_operator(seed)
            for operator in (sampled, replace_fields(sampled, approach_tilt_deg=0.0)):
                dist, off, coverage, between = [], [], 0.0, np.nan
                for tick, _ in handheld_approach(env, seed, clutter_objects(catalog, seed), operator):
                    dist.append(tick.distance_m)
                    off.append(np.abs(tick.centre).max() if tick.depth_m > 0 else np.inf)
                    if tick.phase != "approach":  # arrived at the pre-grasp
                        seg = SegmentationRig(env.model, sim.image_height, sim.image_width)
                        coverage = float(seg.mask(env.data, WRIST_CAMERA, object_body_name(0)).mean())
                        seg.close()
                        tips, _ = project(env.model, env.data, WRIST_CAMERA, fingertips(env), sim.image_height, sim.image_width)
                        thumb, fingers = tips[0], tips[1:].mean(axis=0)
                        between = float((tick.centre - thumb) @ (fingers - thumb) / np.sum((fingers - thumb) ** 2))
                out.append(Approach(operator.approach_tilt_deg, np.array(dist), np.array(off), coverage, between))
    finally:
        env.close()
    return out


def fingertips(env: DexEnv) -> np.ndarray:
    """(n_fingers, 3) world positions of the fingertip capsules' distal ends, the thumb first."""
    m, d = env.model, env.data
    out = []
    for name in env.hand_names.tip_geoms:
        g = m.geom(name).id
        out.append(d.geom_xpos[g] + d.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g][1])
    return np.array(out)


@pytest.fixture(scope="module", params=["xhand", "coupled6"])
def approaches(request, catalog) -> list[Approach]:
    return run_approaches(catalog, request.param)


def test_target_is_centred_and_large_at_the_pregrasp(approaches):
    at_pregrasp = np.array([a.off_centre[-1] for a in approaches])
    coverage = np.array([a.coverage for a in approaches])
    assert at_pregrasp.max() <= PREGRASP_TOL, f"target off-centre at the pre-grasp: {np.round(at_pregrasp, 2)}"
    assert coverage.min() >= MIN_COVERAGE and np.median(coverage) >= MEDIAN_COVERAGE, f"target pixel share: {np.round(coverage, 3)}"
    between = np.array([a.between for a in approaches])
    assert np.all((between > 0) & (between < 1)), f"target not between the thumb and the fingertips in the image: {np.round(between, 2)}"


def test_target_stays_in_view_over_the_last_20cm(approaches):
    near = np.concatenate([a.off_centre[a.distance_m <= 0.10] for a in approaches])
    last20 = np.concatenate([a.off_centre[a.distance_m <= 0.20 + 1e-6] for a in approaches])
    assert near.max() <= LAST_10CM_TOL, f"last 10 cm: worst off-centre {near.max():.2f}"
    assert np.mean(last20 < 1.0) >= LAST_20CM_INSIDE, f"last 20 cm: in view {np.mean(last20 < 1.0):.1%} of the ticks"
    assert np.median(last20) <= LAST_20CM_MEDIAN, f"last 20 cm: median off-centre {np.median(last20):.2f}"
    vertical = [a for a in approaches if a.tilt_deg == 0.0]
    assert vertical and all(a.off_centre.max() < 1.0 for a in vertical), [round(a.off_centre.max(), 2) for a in vertical]
