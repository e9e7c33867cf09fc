"""bench_policy's data-path ratios are taken inside each round, then the median over rounds: a slow spell
that hits one round's runs alike does not move them, as the ratio of the rows' medians would."""

from benchmarks import policy


def test_ratios_are_medians_of_per_round_ratios():
    # (samples/s wall, compute samples/s, cache s); round 2 ran on a machine half as fast
    runs = {
        "decode": [(50.0, 100.0, 0.0)],
        "frame_cache": [(96.0, 100.0, 0.1), (48.0, 50.0, 0.0), (100.0, 104.0, 0.0)],
        "sft_frozen_vision": [(290.0, 300.0, 1.0), (155.0, 160.0, 0.0), (280.0, 290.0, 0.0)],
        "sft_frozen_vision_bf16": [(290.0, 300.0, 0.0), (150.0, 150.0, 0.0), (310.0, 312.0, 0.0)],
    }
    out = policy.round_ratios(runs)
    assert out["sft_compute_over_full_compute"] == 3.0  # per round 3.0, 3.2, 2.79; medians' ratio would say 2.9
    assert out["sft_wall_over_full_compute"] == 2.9  # 2.9, 3.1, 2.69
    assert out["sft_bf16_compute_over_full_compute"] == 3.0  # 3.0, 3.0, 3.0
    assert out["frame_cache_over_compute"] == 0.96
    assert out["decode_over_compute"] == 0.5  # the one decode round, against the first frame-cache round
    assert out["frame_cache_over_decode"] == 1.9


def test_each_policy_is_benchmarked_at_the_dropout_its_stage_trains_with():
    class Stage:
        def __init__(self, dropout):
            self.dropout = dropout

    class Params:
        hand_vla = Stage(0.0)
        pi_uni = Stage(0.1)

    got = {name: policy.as_trained(spec, Params())["config"]["dropout"] for name, spec in policy.POLICIES.items()}
    assert got == {"hand_dexgrasp_vla": 0.0, "arm_hand_pi_uni_enhance": 0.1}
    assert "dropout" not in policy.POLICIES["hand_dexgrasp_vla"]["config"]  # the table itself is left alone
