"""bench_parallel's rates: the runs alternate, each round in another order, and a speedup is the median of
ratios taken within one round (a slow spell that hits one round does not decide it)."""

import pytest

from benchmarks import parallel


def test_rounds_alternate_and_ratios_are_taken_within_a_round(monkeypatch):
    calls = []
    # round 1 runs on a machine twice as slow; in round 2 the 2-worker runs alone hit a spell
    seconds = {"local_1_worker": [10.0, 20.0, 10.0], "local_2_workers": [5.0, 10.0, 6.0], "dask_local_cluster_2_workers": [5.5, 11.0, 6.0]}

    def fake(cfg, workers, specs, sim, *, warm_up=False):
        name = next(n for n, run in parallel.RUNS.items() if run == (cfg, workers))
        if warm_up:
            calls.append(("warm", name))
            return 0.0
        r = sum(1 for c in calls if c[0] == "timed") // len(parallel.RUNS)
        calls.append(("timed", name))
        return seconds[name][r]

    monkeypatch.setattr(parallel, "_seconds", fake)
    out = parallel.collection_rates(list(range(8)), None, 3)
    timed = [n for kind, n in calls if kind == "timed"]
    names = list(parallel.RUNS)
    assert [n for kind, n in calls if kind == "warm"] == names
    assert timed == names + names[1:] + names[:1] + names[2:] + names[:2]
    assert out["speedup_2_vs_1_by_round"] == [2.0, 2.0, 1.667] and out["speedup_2_vs_1"] == 2.0  # 10 / 6 from the medians
    assert out["dask_speedup_2_vs_1"] == pytest.approx(10 / 5.5, abs=1e-3)
    assert out["local_1_worker"]["seconds_by_round"] == [10.0, 20.0, 10.0] and out["local_1_worker"]["seconds"] == 10.0
    assert out["local_2_workers"]["episodes_per_min"] == pytest.approx(60 * 8 / 6.0)
