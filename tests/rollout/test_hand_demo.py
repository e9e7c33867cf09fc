"""Hand demonstrations: deterministic episodes, the recorded features, a plan covering every object."""

import numpy as np

from pipeline.config import HandDemosConfig, SimConfig
from pipeline.rollout.hand_demo import plan_hand_demos, run_hand_demo


def test_plan_matches_the_paper_counts_and_is_deterministic(catalog):
    cfg = HandDemosConfig()
    a, b = plan_hand_demos(cfg, catalog, 0), plan_hand_demos(cfg, catalog, 0)
    assert [s.source for s in a].count("controller") == 68 and [s.source for s in a].count("teleop") == 150
    assert a == b and a != plan_hand_demos(cfg, catalog, 1)
    assert {s.object for s in a if s.source == "teleop"} == set(catalog.names("hand_train"))
    assert [s.index for s in a] == list(range(218))


def test_episode_is_recorded_and_reproducible(catalog):
    spec = plan_hand_demos(HandDemosConfig(n_controller=1, n_teleop=1), catalog, 0)
    for s in spec:
        d1, d2 = run_hand_demo(SimConfig(), catalog, s), run_hand_demo(SimConfig(), catalog, s)
        T = len(d1.frames["action"])
        assert 60 < T < 200
        shapes = {k: v.shape[1:] for k, v in d1.frames.items()}
        assert shapes == {"provenance.hand_source": (1,), "observation.state": (12,), "observation.effort": (12,), "observation.tactile.raw": (5, 10, 12, 3),
                          "observation.tactile.force": (5, 3), "observation.tactile.slip": (5,), "action": (12,)}
        for k in d1.frames:
            np.testing.assert_array_equal(d1.frames[k], d2.frames[k])
        assert d1.meta == d2.meta and d1.meta["source"] == s.source and isinstance(d1.meta["success"], bool)
        assert d1.frames["observation.tactile.raw"][0].sum() == 0  # recording starts before contact
