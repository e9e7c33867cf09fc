"""Camera figures and the wrist camera's approach check (a command-line tool, layer 6).

    python -m pipeline.sim.views [out.png]                    the three cameras, arm and handheld mode
    python -m pipeline.sim.views --wrist-strip out.png         wrist frames along one handheld clutter approach

`handheld_approach` steps one approach of the simulated handheld operator to a top-down pre-grasp
in a clutter scene (then, optionally, the force-adaptive controller closing the hand) and yields
every tick; tests/sim/test_wrist_camera.py measures the wrist view along it, and the strip shows it.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from dataclasses import dataclass
from dataclasses import replace as replace_fields
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from pipeline.config import HandDemosConfig, ObjectsConfig, SimConfig, replace
from pipeline.control.grasp_planner import top_down_pregrasp
from pipeline.control.slots import make_hand_policy
from pipeline.operators.handheld_operator import HandheldOperator, HandheldOperatorParams, sample_params
from pipeline.seeding import derive_seed, rng
from pipeline.sim.cameras import project
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import WRIST_CAMERA
from pipeline.sim.objects import Catalog, make_catalog
from pipeline.sim.world import object_body_name

CHECK_DISTANCE_M = 0.20  # how far out the approach starts for the wrist check (the operator's default is 0.10)
CLOSER = "force_adaptive"  # the hand policy that closes the hand after the approach
CLUTTER_OBJECTS = (3, 6)  # objects in a clutter scene, the target included (as hand_vla_demos lays them out)


def render_views(out: Path, size: tuple[int, int] = (240, 320)) -> Path:
    """Arm mode and handheld mode, clutter scene, all three cameras side by side."""
    sim = replace(SimConfig(), render=True, image_height=size[0], image_width=size[1])
    catalog = Catalog(make_catalog(ObjectsConfig(), seed=0))
    rows = []
    for mode in ("arm", "handheld"):
        env = DexEnv(sim, catalog, EnvOptions(mode=mode, scene="pick_place", n_objects=3, split="arm_train"))
        obs, _ = env.reset(seed=0)
        rows.append(np.concatenate([obs[f"image_{c}"] for c in sim.cameras], axis=1))
        env.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(rows, axis=0)).save(out)
    return out


def check_operator(seed: int, distance_m: float = CHECK_DISTANCE_M) -> HandheldOperatorParams:
    """A handheld operator drawn from hand_demos' `operator_*` ranges (as every collection draws
    them), starting `distance_m` from the pre-grasp at the sampled speed of its usual 10 cm reach."""
    p = sample_params(rng(seed, "wrist_check", "operator"), HandDemosConfig().ranges("operator"))
    scale = distance_m / p.approach_distance_m
    return replace_fields(p, approach_distance_m=distance_m, approach_s=p.approach_s * scale)


@dataclass
class ApproachTick:
    """One tick of a handheld approach, as the wrist camera sees it."""

    phase: str  # the operator's phase: approach, then grasp (the hand closing at the pre-grasp)
    distance_m: float  # hand base to where the operator puts it at the pre-grasp
    centre: np.ndarray  # (2,) the target object's centre in normalised wrist-image coordinates (x right, y up, +-1 at the edges)
    depth_m: float  # the centre's depth along the wrist camera's axis (<= 0: behind it)


def clutter_objects(catalog: Catalog, seed: int, n_objects: tuple[int, int] = CLUTTER_OBJECTS, split: str = "hand_train") -> list[str]:
    """A seeded clutter of n_objects[0]..n_objects[1] objects of `split`; the first is the target."""
    r = rng(seed, "wrist_check", "objects")
    n = int(r.integers(n_objects[0], n_objects[1] + 1))
    return [str(x) for x in r.choice(catalog.names(split), size=n, replace=False)]


def handheld_approach(
    env: DexEnv, seed: int, objects: list[str], operator: HandheldOperatorParams, close_s: float = 0.0
) -> Iterator[tuple[ApproachTick, dict]]:
    """Reset `env` (handheld, any scene) to `objects` (the first is the target) laid out from `seed`,
    then yield (tick, observation) for every tick of the operator's approach to the target's
    top-down pre-grasp, the hand held open, and for `close_s` after it with the force-adaptive
    controller closing the hand (needs sim.tactile)."""
    obs, _ = env.reset(seed=seed, options={"objects": objects})
    row = env.catalog.row(objects[0])
    pregrasp = top_down_pregrasp(env.hand, obs["object_pose"].astype(float), (row.size_x, row.size_y, row.size_z))
    op = HandheldOperator(operator, pregrasp, rng(seed, "wrist_check", "tremor"), env.dt)
    obs, _ = env.reset(seed=seed, options={"objects": objects, "hand_pose": op.start_pose})
    closer = make_hand_policy(CLOSER, hand=env.hand, dt=env.dt, seed=derive_seed(seed, "closer")) if close_s > 0 else None
    target = env.model.body(object_body_name(0)).id
    h, w = env.sim.image_height, env.sim.image_width
    hand, arrived_t, closing = obs["hand_target"].copy(), None, False  # the open pose until the pre-grasp
    while True:
        centre, depth = project(env.model, env.data, WRIST_CAMERA, env.data.xpos[target], h, w)
        tick = ApproachTick(op.phase, float(np.linalg.norm(obs["ee_pose"][:3] - op.target[:3])), centre[0], float(depth[0]))
        yield tick, obs
        if op.phase != "approach":
            arrived_t = op.t if arrived_t is None else arrived_t
            if op.t >= arrived_t + close_s - 1e-9:
                return
        base = op.step(hand_closed=False)
        if arrived_t is not None and closer is not None:
            if not closing:
                closer.reset()
                closing = True
            hand = closer.act(obs)
        obs, *_ = env.step({"base": base, "hand": hand})


def render_wrist_strip(
    out: Path, hand: str = "xhand", seed: int = 2, size: tuple[int, int] = (240, 320),
    marks_m: tuple[float, ...] = (0.20, 0.16, 0.12, 0.08, 0.04, 0.0), closing_s: tuple[float, ...] = (0.3, 0.8),
) -> Path:  # fmt: skip
    """Wrist frames along one handheld clutter approach (`hand_train` objects, the simulated operator
    from `check_operator(seed)`), each the first tick within a mark of the pre-grasp, then frames
    `closing_s` after it while the force-adaptive controller closes the hand; a scene_left row below."""
    sim = replace(SimConfig(), hand=hand, render=True, tactile=True, image_height=size[0], image_width=size[1], cameras=(WRIST_CAMERA, "scene_left"))
    catalog = Catalog(make_catalog(ObjectsConfig(), seed=0))
    env = DexEnv(sim, catalog, EnvOptions(mode="handheld", scene="clutter", max_time_s=60.0))
    operator = check_operator(seed)
    frames: list[tuple[str, dict]] = []
    marks, closing, arrival = list(marks_m), list(closing_s), None
    try:
        for tick, obs in handheld_approach(env, seed, clutter_objects(catalog, seed), operator, close_s=max(closing_s)):
            arrived = tick.phase != "approach"
            arrival = env.time if arrived and arrival is None else arrival
            if marks and (tick.distance_m <= marks[0] + 0.004 or arrived):
                frames.append((f"{100 * tick.distance_m:.0f} cm" if not arrived else "pre-grasp", obs))
                marks.pop(0)
            elif arrived and closing and env.time >= arrival + closing[0] - 1e-9:
                frames.append((f"closing +{closing.pop(0):.1f} s", obs))
        target = env.layout.objects[0].name
    finally:
        env.close()
    wrist = np.concatenate([_label(o[f"image_{WRIST_CAMERA}"], text) for text, o in frames], axis=1)
    scene = np.concatenate([o["image_scene_left"] for _, o in frames], axis=1)
    title = (f"wrist camera along one handheld approach to the {target} (hand {hand}, clutter seed {seed}; simulated "
             f"handheld operator, tilt {operator.approach_tilt_deg:.0f} deg, from {100 * CHECK_DISTANCE_M:.0f} cm; "
             f"then the force-adaptive controller closes). Below: scene_left.")  # fmt: skip
    header = Image.new("RGB", (wrist.shape[1], 22), (255, 255, 255))
    ImageDraw.Draw(header).text((6, 5), title, fill=(0, 0, 0))
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate([np.asarray(header), wrist, scene], axis=0)).save(out)
    return out


def _label(img: np.ndarray, text: str) -> np.ndarray:
    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    draw.rectangle((0, 0, 8 + 6 * len(text), 16), fill=(255, 255, 255))
    draw.text((4, 3), text, fill=(0, 0, 0))
    return np.asarray(im)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m pipeline.sim.views", description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path, default=Path("docs/world_views.png"), help="the three camera views (default: %(default)s)")
    ap.add_argument("--wrist-strip", type=Path, metavar="PNG", help="write the wrist strip here instead")
    ap.add_argument("--hand", default="xhand", help="hand model of the wrist strip (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=2, help="clutter scene and operator of the wrist strip (default: %(default)s)")
    args = ap.parse_args(argv)
    print(render_wrist_strip(args.wrist_strip, args.hand, args.seed) if args.wrist_strip else render_views(args.out))


if __name__ == "__main__":
    main()
