"""Item 4: MuJoCo's warnings are read after every tick; an unstable episode is marked, kept out of
datasets and counted as a failure; the objects that went unstable in grasp_check no longer do."""

from __future__ import annotations

import numpy as np

from pipeline.config import GraspCheckConfig, HandDemosConfig, SimConfig
from pipeline.sim import physics
from pipeline.rollout.grasp_check import grasp_trial
from pipeline.rollout.hand_demo import hand_demo_episode, plan_hand_demos, run_hand_demo
from pipeline.sim.env import DexEnv, EnvOptions


def _kick_at(monkeypatch, tick: int) -> None:
    """Make the physics blow up once, as an unstable contact does: a velocity beyond MuJoCo's limit."""
    step = DexEnv.step

    def kicked(self, action):
        if round(self.time / self.dt) == tick:
            self.data.qvel[0] = 1e12
        return step(self, action)

    monkeypatch.setattr(DexEnv, "step", kicked)


def test_the_grasp_check_objects_that_blew_up_are_stable_now(catalog):
    for name in ("green dice", "pink mug"):  # 20 g dice squeezed by the thumb; thumb on a mug's cylinder
        result = grasp_trial(SimConfig(), catalog, name, GraspCheckConfig(), 0)
        assert result.unstable == "" and result.held, result


def test_with_the_old_line_search_cap_the_dice_blows_up_and_is_flagged(monkeypatch, catalog):
    monkeypatch.setitem(physics.SOLVER_OPTIONS, "ls_iterations", 20)  # the cap the project had before
    result = grasp_trial(SimConfig(), catalog, "green dice", GraspCheckConfig(), 0)
    assert result.unstable.startswith("sim_unstable: bad_qacc") and not result.held


def test_an_unstable_episode_is_marked_and_fails(monkeypatch, catalog, tmp_path):
    from pipeline.sim.objects import save_catalog

    spec = plan_hand_demos(HandDemosConfig(n_controller=1, n_teleop=0), catalog, seed=0)[0]
    _kick_at(monkeypatch, 20)
    demo = run_hand_demo(SimConfig(), catalog, spec)
    health = demo.meta["health"]
    assert health["unstable"] and "bad_qvel" in health["reason"] and demo.meta["success"] is False
    save_catalog(catalog.df, tmp_path / "catalog.parquet")
    meta, _ = hand_demo_episode(SimConfig(), tmp_path / "catalog.parquet", spec)
    assert meta.invalid_reason.startswith("sim_unstable: bad_qvel")  # collect() rejects it (test_datasets.py)


def test_env_reports_health_every_tick(catalog):
    env = DexEnv(SimConfig(), catalog, EnvOptions(mode="handheld"))
    try:
        obs, _ = env.reset(seed=0)
        *_, info = env.step({"hand": obs["hand_target"]})
        assert info["physics"] == {"unstable": False, "warnings": {}, "reason": ""}
        env.data.qvel[0] = np.inf
        *_, info = env.step({"hand": obs["hand_target"]})
        assert info["physics"]["unstable"] and info["physics"]["warnings"]
    finally:
        env.close()
