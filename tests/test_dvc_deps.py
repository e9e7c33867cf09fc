"""dvc.yaml is complete: every stage's deps cover every project module its command can reach (imports
at any depth, registry and importlib strings included), and its outputs are the paths of pipeline/paths.py."""

from pathlib import Path

import yaml

from pipeline import codegraph, paths

ROOT = Path(__file__).resolve().parents[1]


def stages() -> dict:
    return yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]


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
    known |= {paths.teleop_demo_dataset(v).root for v in paths.TELEOP_DEMO_DATASET_NAMES}
    for name, s in stages().items():
        for kind in ("outs", "metrics", "plots"):
            for out in s.get(kind, []):
                out = next(iter(out)) if isinstance(out, dict) else out
                # an output folder holds paths of pipeline/paths.py (models/lstm_hand: its policy.pt)
                assert out in known or any(Path(out) in Path(k).parents for k in known), (
                    f"stage {name}: {kind} {out} is not (a folder of) a path of pipeline/paths.py"
                )
