"""The results summary: rows from real reports or `missing`, intervals, McNemar/Holm directions, the README section."""

import json
import subprocess
from pathlib import Path

import pytest

from pipeline.reports import summary as S
from pipeline.reports.compare import changed
from pipeline.reports.compare import main as compare_main
from pipeline.reports.paper import PAPER_ROWS, Ours, PaperRow

ROOT = Path(__file__).resolve().parents[2]


def _eval_report(lstm_successes: list[bool]) -> dict:
    trials = [{"policy": p, "split": s, "trial": i, "success": ok, "object": "o"}
              for s in ("hand_train", "unseen") for p in ("force_adaptive", "hand_teleop") for i, ok in enumerate([True] * 8 + [False] * 2)]  # fmt: skip
    trials += [{"policy": "lstm", "split": s, "trial": i, "success": ok, "object": "o"} for s in ("hand_train", "unseen") for i, ok in enumerate(lstm_successes)]
    return {"trials": trials}


def _teleop_report() -> dict:
    success = lambda k, n: {"success": k, "trials": n, "rate": round(k / n, 4), "ci95_low": 0.5, "ci95_high": 0.99}  # noqa: E731
    return {"variants": {"shared": {"success": success(9, 10)}, "full": {"success": success(7, 10)}},
            "operator_time": {"shared": {"trajectories_per_hour": 120.04}, "full": {"trajectories_per_hour": 100.0}}}  # fmt: skip


def _sa_report() -> dict:
    """sa_demos' report as the collection-rate rows read it (the same modelled figures as _teleop_report's)."""
    return {"attempts": {"shared": {"attempts": 10}, "full": {"attempts": 10}}, "operator_time": _teleop_report()["operator_time"]}


def _rows(summary: dict) -> dict:
    return {r["key"]: r for t in summary["tables"] for r in t["rows"]} | {r["key"]: r for r in summary["pipeline"]}


def test_nothing_run_means_every_row_missing_and_no_number():
    s = S.build({})
    assert s["counts"]["paper_rows"] == len(PAPER_ROWS) == s["counts"]["missing"] and s["counts"]["measured"] == 0
    assert all(r["ours"] is None and r["status"] == "missing" for r in _rows(s).values())
    md = S.markdown(s)
    assert md.count("| missing |") == len(PAPER_ROWS) + len(S.PIPELINE_ROWS)
    assert S.metrics(s)["ours"] == {}
    # every table of the paper is there, in the paper's order, with its figures
    assert [t["table"] for t in s["tables"]] == list(S.TABLES)
    assert _rows(s)["dexgrasp_vla.clutter"]["paper"] == 95.5 and _rows(s)["pi_uni.unseen"]["paper"] == 85.6


def test_measured_rows_carry_n_wilson_interval_and_source_stage():
    s = S.build({"lstm_hand_eval": _eval_report([True] * 9 + [False]), "teleop_demo": _teleop_report(), "sa_demos": _sa_report()})
    rows = _rows(s)
    lstm = rows["pipeline.lstm_unseen"]["ours"]
    assert (lstm["successes"], lstm["n"], lstm["value"]) == (9, 10, 0.9)
    assert lstm["ci95"] == pytest.approx([0.5958, 0.9821], abs=1e-4)  # Wilson 9/10
    shared = rows["collection_rate.main_shared"]
    assert shared["ours"]["value"] == 120.0 and shared["ours"]["n"] == 10 and shared["stage"] == "sa_demos"
    assert rows["pipeline.teleop_rate_shared"]["ours"]["value"] == 120.0  # the force-adaptive copilot's rate: a reference row
    assert shared["direction"]["verdict"] == "same direction, untested"  # modelled values: no test, never "reproduced"
    assert s["counts"]["measured"] == 2 and s["counts"]["reproduced"] == 0
    assert S.metrics(s)["ours"]["collection_rate"] == {"main_full": 100.0, "main_shared": 120.0}
    md = S.markdown(s)
    assert "90.0 % (9/10; 59.6–98.2)" in md and "120 traj/h (n = 10 sessions, modelled)" in md


def _table(trials_a: dict, trials_b: dict, trials_c: dict) -> tuple[list[PaperRow], dict]:
    rows = [PaperRow("t", "a", "a", 20.0, "%", "x"), PaperRow("t", "b", "b", 70.0, "%", "x", compare_to="a"),
            PaperRow("t", "c", "c", 90.0, "%", "x", compare_to="b")]  # fmt: skip
    return rows, {"a": Ours.rate(trials_a), "b": Ours.rate(trials_b), "c": Ours.rate(trials_c)}


def test_direction_is_mcnemar_with_holm_across_the_table():
    n = 40
    a = {i: i < 8 for i in range(n)}  # 20 %
    b = {i: i < 28 for i in range(n)}  # 70 %: 20 pairs only b, 0 only a
    c = {i: i < 28 or i in (30, 31, 32, 33, 34) for i in range(n)}  # 5 more: p = 0.0625 unadjusted
    rows, ours = _table(a, b, c)
    d = S._directions(rows, ours)
    assert d["b"]["verdict"] == "reproduced" and d["b"]["only_first"] == 0 and d["b"]["only_second"] == 20
    assert d["c"]["verdict"] == "not significant" and d["c"]["p_value"] == pytest.approx(0.0625)
    assert d["c"]["p_holm"] >= d["c"]["p_value"]
    # the paper's ordering reversed, significantly
    rows, ours = _table(b, a, a)
    assert S._directions(rows, ours)["b"]["verdict"] == "reversed"


def test_holm_can_take_a_comparison_below_alpha_above_it():
    n = 60
    base = {i: False for i in range(n)}
    six = {i: i < 6 for i in range(n)}  # 6 discordant pairs: p = 0.03125
    rows, ours = _table(base, six, {i: i < 12 for i in range(n)})
    d = S._directions(rows, ours)
    assert d["b"]["p_value"] == pytest.approx(0.03125) and d["b"]["p_holm"] == pytest.approx(0.0625)
    assert d["b"]["verdict"] == "not significant"


def test_readme_results_section_is_generated_from_the_committed_summary():
    summary = json.loads((ROOT / "reports/summary.json").read_text())
    text = (ROOT / "README.md").read_text()
    assert S.readme_section(summary) in text, "README Results section is stale: run `python -m pipeline.reports.summary`"


def test_update_readme_needs_the_markers(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("# x\n")
    with pytest.raises(ValueError, match="no generated Results section"):
        S.update_readme(readme, S.build({}))
    readme.write_text(f"# x\n\n{S.README_START}\nold\n{S.README_END}\n\nmore\n")
    assert S.update_readme(readme, S.build({})) is True
    assert readme.read_text().endswith("\n\nmore\n") and "old" not in readme.read_text()
    assert S.update_readme(readme, S.build({})) is False


def test_figure_and_csv(tmp_path):
    s = S.build({"lstm_hand_eval": _eval_report([True] * 7 + [False] * 3), "teleop_demo": _teleop_report(), "sa_demos": _sa_report()})
    assert S.plot(s, tmp_path / "summary.png").stat().st_size > 10_000
    lines = S.write_rows_csv(s, tmp_path / "rows.csv").read_text().splitlines()
    assert lines[0] == "row,ours,paper" and "collection_rate.main_shared,120.0,110.0" in lines and "pipeline.lstm_unseen,70.0," in lines


def test_compare_lists_changed_rows_between_commits(tmp_path, monkeypatch, capsys):
    git = lambda *a: subprocess.run(["git", *a], cwd=tmp_path, check=True, capture_output=True)  # noqa: E731
    git("init", "-q")
    (tmp_path / "reports").mkdir()
    for i, lstm in enumerate(([True] * 9 + [False], [True] * 6 + [False] * 4)):
        s = S.build({"lstm_hand_eval": _eval_report(lstm), "teleop_demo": _teleop_report(), "sa_demos": _sa_report()})
        (tmp_path / "reports/summary.json").write_text(json.dumps(s))
        git("add", "-A")
        git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", f"c{i}")
    monkeypatch.chdir(tmp_path)
    assert compare_main(["HEAD~1", "HEAD"]) == 0
    out = capsys.readouterr().out
    assert "| pipeline.lstm_hand_train | 90.0 % (9/10" in out and "60.0 % (6/10" in out
    assert "collection_rate" not in out  # unchanged rows are not listed
    assert changed(None, None) == []
    with pytest.raises(Exception, match="'nope' is not a commit"):
        compare_main(["nope"])
