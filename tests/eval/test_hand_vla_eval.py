"""Closed-loop hand evaluation on the hand_vla_eval plan: untriggered policies act from the first tick,
cameras render only when read, the occlusion protocol blacks out images on its schedule, trials resume."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.config import HandDemosConfig, HandVLAEvalConfig, ObjectsConfig, SimConfig, replace
from pipeline.data.schema import Source
from pipeline.eval.hand_vla import HandContender, evaluate
from pipeline.eval.hand_vla_plan import plan_split
from pipeline.rollout.hand_demo import ClosedLoop, run_handheld_grasp
from pipeline.sim.hand import WRIST_CAMERA
from pipeline.sim.objects import Catalog, make_catalog

SIM = replace(SimConfig(), image_height=48, image_width=64)


class Probe:
    """A hand policy that holds the open pose and records what it was shown; it 'plans' every 4th tick."""

    name = "probe"

    def __init__(self, open_pose: np.ndarray) -> None:
        self.open, self.seen, self.ticks = open_pose, [], 0

    def reset(self, seed: int | None = None) -> None:
        self.ticks = 0

    def reads_observation(self) -> bool:
        return self.ticks % 4 == 0

    def act(self, obs: dict) -> np.ndarray:
        image = obs.get(f"image_{WRIST_CAMERA}")
        self.seen.append((self.ticks, None if image is None else int(image.max())))
        self.ticks += 1
        return self.open


@pytest.fixture(scope="module")
def catalog() -> Catalog:
    return Catalog(make_catalog(ObjectsConfig(), seed=0))


@pytest.fixture(scope="module")
def trials(catalog: Catalog) -> list:
    return plan_split("clutter", "hand_train", 2, catalog, 0, (3, 4), HandDemosConfig().ranges("operator"))


def _run(catalog, trial, closed_loop):
    from pipeline.sim.hand import hand_spec

    probe = Probe(hand_spec(SIM.hand).open_targets())
    run = run_handheld_grasp(SIM, catalog, trial.objects, trial.seed, trial.operator, probe, Source.POLICY, closed_loop=closed_loop)
    return probe, run


def test_an_untriggered_policy_drives_the_hand_from_the_first_tick(catalog, trials):
    t = trials[0]
    triggered, _ = _run(catalog, t, ClosedLoop(trigger=True))
    untriggered, _ = _run(catalog, t, ClosedLoop(trigger=False))
    approach_ticks = int(round(t.operator.approach_s * SIM.control_hz))
    assert len(untriggered.seen) - len(triggered.seen) == pytest.approx(approach_ticks, abs=1)


def test_cameras_render_only_on_the_ticks_the_policy_reads_them(catalog, trials):
    probe, _ = _run(catalog, trials[1], ClosedLoop(trigger=False, cameras=(WRIST_CAMERA,)))
    rendered = [tick for tick, peak in probe.seen if peak]
    assert rendered and all(tick % 4 == 0 for tick in rendered)  # the other ticks' images are black
    assert len(rendered) >= 0.9 * len([1 for tick, _ in probe.seen if tick % 4 == 0])


def test_occlusion_protocol_blacks_out_images_on_its_schedule(catalog):
    cfg = HandVLAEvalConfig()
    (trial,) = plan_split("occlusion", "hand_train", 1, catalog, 0, (3, 4), HandDemosConfig().ranges("operator"))
    probe = Probe(np.zeros(1))
    from pipeline.sim.hand import hand_spec

    probe.open = hand_spec(SIM.hand).open_targets()
    probe.reads_observation = lambda: True  # read every tick: see every frame
    run = run_handheld_grasp(SIM, catalog, trial.objects, trial.seed, trial.operator, probe, Source.POLICY,
                             closed_loop=ClosedLoop(trigger=False, cameras=(WRIST_CAMERA,), protocol=cfg))  # fmt: skip
    dt = 1.0 / SIM.control_hz
    t0 = trial.operator.approach_s
    times = np.array([tick * dt for tick, _ in probe.seen])
    peaks = np.array([peak for _, peak in probe.seen])
    assert times[-1] == pytest.approx(t0 + cfg.visible_s + cfg.occluded_s, abs=2 * dt)
    visible = times < t0 + cfg.visible_s - dt
    dark = times > t0 + cfg.visible_s + dt
    assert (peaks[visible] > 0).all() and (peaks[dark] == 0).all()
    assert not run.held  # an open hand holds nothing through the protocol


def test_evaluation_rows_are_paired_and_resume(tmp_path: Path, catalog, trials, monkeypatch):
    import pipeline.eval.hand_vla as hv
    from pipeline.sim import objects

    monkeypatch.setattr(objects, "cached_catalog", lambda path: catalog)
    monkeypatch.setattr(hv, "cached_catalog", lambda path: catalog)
    contenders = [
        HandContender("force_adaptive", trigger=True, sampled_controller=True),
        HandContender("force_adaptive", label="force_adaptive_untriggered", trigger=False, sampled_controller=True),
    ]
    demos, cfg = HandDemosConfig(), HandVLAEvalConfig()
    rows = evaluate(SIM, tmp_path / "catalog.parquet", demos, cfg, trials, contenders, 1, tmp_path / "staging")
    assert [(r["policy"], r["trial"]) for r in rows] == [(c.name, t.index) for t in trials for c in contenders]
    assert {r["triggered"] for r in rows if r["policy"] == "force_adaptive"} == {True}
    kept = sorted(p.name for p in (tmp_path / "staging").glob("*.json"))
    assert len(kept) == 4

    def fail(job):
        raise AssertionError("a kept trial ran again")

    monkeypatch.setattr(hv, "_trial", fail)
    assert evaluate(SIM, tmp_path / "catalog.parquet", demos, cfg, trials, contenders, 1, tmp_path / "staging") == rows
    with pytest.raises(ValueError, match="unique"):
        evaluate(SIM, tmp_path / "c", demos, cfg, trials, [contenders[0], contenders[0]], 1, tmp_path / "s2")
