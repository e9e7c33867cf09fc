import pytest

from pipeline.eval.stats import rate_summary, wilson_interval


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(50, 50)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.9287, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    assert rate_summary(45, 50)["rate"] == 0.9


def test_mcnemar_exact_known_values():
    from pipeline.eval.stats import mcnemar_exact

    assert mcnemar_exact(1, 9) == pytest.approx(0.021484375)  # scipy.stats.binomtest(1, 10).pvalue
    assert mcnemar_exact(9, 1) == mcnemar_exact(1, 9)
    assert mcnemar_exact(0, 0) == 1.0 and mcnemar_exact(5, 5) == 1.0
    assert mcnemar_exact(0, 6) == pytest.approx(0.03125)
    with pytest.raises(ValueError, match="b=-1"):
        mcnemar_exact(-1, 2)


def test_holm_adjusts_in_input_order():
    from pipeline.eval.stats import holm

    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5]) == [0.5] and holm([]) == []
    assert holm([0.4, 0.9]) == pytest.approx([0.8, 0.9])


def test_paired_comparison_counts_only_shared_trials():
    from pipeline.eval.stats import paired_comparison

    first = {0: True, 1: True, 2: False, 3: True, 9: True}
    second = {0: False, 1: True, 2: True, 3: False}
    out = paired_comparison(first, second)
    assert out["pairs"] == 4 and out["only_first"] == 2 and out["only_second"] == 1
