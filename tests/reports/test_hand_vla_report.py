"""The hand_vla_eval report: rates per protocol and split, paired McNemar with Holm, headline keys, figure."""

from pipeline.artifacts import headline as pick
from pipeline.eval.stats import mcnemar_exact
from pipeline.reports.hand_vla import compared_pairs, headline, plot, summarise


def rows():
    out = []
    for i in range(40):
        split = "hand_train" if i < 30 else "unseen"
        trial = i if i < 30 else i - 30
        for policy, triggered, ok in (
            ("force_spatial", False, i % 10 != 0),  # 36/40
            ("none", False, i % 2 == 0),  # 20/40
            ("lstm", True, i % 4 != 0),  # 30/40
        ):
            out.append({"policy": policy, "triggered": triggered, "protocol": "occlusion", "split": split, "object": f"o{i % 7}",
                        "trial": trial, "success": ok, "sim_unstable": False})  # fmt: skip
    return out


def test_rates_pairs_and_holm():
    report = summarise(rows(), learned=["force_spatial", "none"])
    s = report["occlusion"]["success"]
    assert (s["force_spatial"]["success"], s["none"]["success"], s["lstm"]["success"]) == (36, 20, 30)
    assert s["force_spatial"]["by_split"]["unseen"]["trials"] == 10
    assert report["policies"]["lstm"] == {"triggered": True}
    tests = {(t["first"], t["second"]): t for t in report["occlusion"]["comparisons"]}
    assert list(tests) == [("force_spatial", "none"), ("force_spatial", "lstm"), ("none", "lstm")]
    fs_none = tests[("force_spatial", "none")]
    b = sum(1 for i in range(40) if i % 10 != 0 and i % 2 != 0)
    c = sum(1 for i in range(40) if i % 10 == 0 and i % 2 == 0)
    assert (fs_none["only_first"], fs_none["only_second"]) == (b, c)
    assert fs_none["p_value"] == round(mcnemar_exact(b, c), 6)
    assert fs_none["p_holm"] >= fs_none["p_value"] and fs_none["verdict"] == "first better"
    assert report["occlusion"]["trials_per_policy"] == 40


def test_headline_keys_exist_and_plot_writes(tmp_path):
    report = summarise(rows(), learned=["force_spatial", "none"])
    keys = [k for k in headline(report) if k.startswith("occlusion.")]
    picked = pick(report, keys)
    assert picked["occlusion"]["success"]["none"]["rate"] == 0.5 and len(keys) == 2  # learned policies only: baselines in report.json
    assert plot(report, tmp_path / "s.png").stat().st_size > 1000


def test_pairs_put_learned_first():
    assert compared_pairs(["a", "b", "lstm", "fa"], ["a", "b"]) == [("a", "b"), ("a", "lstm"), ("a", "fa"), ("b", "lstm"), ("b", "fa")]


def test_scratch_and_full_compare_with_their_sft_variant_only():
    learned = ["none", "force_spatial", "force_spatial_scratch", "force_spatial_full"]
    pairs = compared_pairs([*learned, "lstm"], learned)
    assert pairs == [("none", "force_spatial"), ("force_spatial", "force_spatial_scratch"), ("force_spatial", "force_spatial_full"),
                     ("none", "lstm"), ("force_spatial", "lstm")]  # fmt: skip


def test_bar_labels_put_suffixes_on_their_own_line():
    from pipeline.reports.hand_vla import _label

    assert _label("vla_force_spatial_scratch", False) == "vla_force_spatial\n(from scratch)"
    assert _label("vla_force_spatial_full", False) == "vla_force_spatial\n(full fine-tune)"
    assert (_label("lstm", True), _label("vla_none", False)) == ("lstm\n(trigger)", "vla_none")
