"""dvc.yaml is complete: every stage's deps cover every project module its command can reach (imports
at any depth, registry and importlib strings included), and its outputs are the paths of pipeline/paths.py."""

from pathlib import Path

from pipeline import codegraph, dvcfile, paths

ROOT = Path(__file__).resolve().parents[1]


def stages() -> dict:
    """The product DAG's stages and the benchmarks' (benchmarks/dvc.yaml, run from the root: wdir ..)."""
    bench = dvcfile.stages(ROOT / "benchmarks/dvc.yaml")
    assert all(s.get("wdir") == ".." for s in bench.values()), "benchmark stages run from the repository root"
    return dvcfile.stages(ROOT / "dvc.yaml") | bench


def uncovered(stage: dict) -> list[str]:
    """The source files the stage's command can run that none of its deps covers."""
    module = stage["cmd"].split("python -m ", 1)[1].split()[0]
    deps = [Path(d) for d in stage.get("deps", [])]
    needed = codegraph.files(codegraph.reachable([module]))
    return [str(f) for f in needed if not any(f == d or d in f.parents for d in deps)]


def test_every_stage_lists_every_module_it_runs():
    missing = {name: files for name, s in stages().items() if (files := uncovered(s))}
    assert missing == {}, f"add these to the stages' deps in dvc.yaml: {missing}"


def test_it_fails_on_a_missing_dep():
    stage = dict(stages()["lstm_hand_eval"])
    stage["deps"] = [d for d in stage["deps"] if d != "pipeline/policies/lstm_hand.py"]
    assert "pipeline/policies/lstm_hand.py" in uncovered(stage)  # reached through the hand-policy registry


def test_outputs_are_the_paths_of_pipeline_paths():
    known = {v for k, v in vars(paths).items() if isinstance(v, str) and not k.startswith("__")}
    known |= {v.root for v in vars(paths).values() if isinstance(v, paths.DatasetPaths)}
    known |= {p for v in paths.all_reports(list(stages())) for p in (v.report, v.metrics)}
    known |= {paths.teleop_demo_dataset(v).root for v in paths.TELEOP_DEMO_DATASET_NAMES}
    for name in stages():
        stage, _, item = name.partition("@")
        known |= set(paths.FOREACH_OUTPUTS[stage](item)) if item else set()
    for name, s in stages().items():
        for kind in ("outs", "metrics", "plots"):
            for out in s.get(kind, []):
                out = next(iter(out)) if isinstance(out, dict) else out
                # an output folder holds paths of pipeline/paths.py (models/lstm_hand: its policy.pt)
                assert out in known or any(Path(out) in Path(k).parents for k in known), (
                    f"stage {name}: {kind} {out} is not (a folder of) a path of pipeline/paths.py"
                )


def test_metrics_are_headline_files_and_reports_are_outputs():
    """`dvc exp show` lists every leaf of every metrics file: those are the small headline files; the
    full report beside each (per-object tables, trials) is an output kept in git, not a metric."""
    pairs = {v.metrics: v.report for v in paths.all_reports(list(stages()))}
    for name, s in stages().items():
        outs = {next(iter(o)) if isinstance(o, dict) else o for o in s.get("outs", [])}
        for out in s.get("metrics", []):
            out = next(iter(out)) if isinstance(out, dict) else out
            assert out in pairs, f"stage {name}: metrics {out} is not the headline file of a ReportPaths"
            assert pairs[out] in outs, f"stage {name}: its full report {pairs[out]} is not among its outs"


def test_report_and_bench_dag_run_after_the_stages_they_read():
    """`report` reads the report of every stage with a summary row, `bench_dag` every stage's report:
    each must be a dep, or DVC may run them first, or not again when those reports change."""
    from benchmarks.dag import SELF, report_of
    from stages.report import SOURCE_STAGES

    st = dvcfile.stages(ROOT / "dvc.yaml")  # bench_dag times the product DAG, not the benchmarks
    rows = {paths.report_of_stage(s).report for s in SOURCE_STAGES if s in st}
    assert rows - set(st["report"]["deps"]) == set()
    assert paths.BENCH_DAG.report in st["report"]["deps"]
    timed = {report_of(s, name) for name, s in st.items() if name not in SELF}
    assert None not in timed, "every stage declares a headline metrics file beside its report"
    assert timed - set(st["bench_dag"]["deps"]) == set()
