"""The DAG end to end on the smoke profile, in a scratch copy of the repository."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pipeline.profiles import apply_profile

ROOT = Path(__file__).resolve().parents[1]


def _copy_repo(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True, capture_output=True, text=True).stdout.split()
    for f in files:
        src = ROOT / f
        if src.is_file() and not f.startswith(("data/", "dvc.lock")):
            (dst / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / f)


@pytest.mark.slow
def test_dvc_repro_smoke_profile(tmp_path):
    _copy_repo(tmp_path)
    for stale in ("reports/sim/grasp_check.json", "reports/bench/sim.json", "reports/objects/summary.json",
                  "reports/hand_demos/metrics.json", "reports/lstm_hand/metrics.json", "reports/teleop_demo/metrics.json",
                  "reports/bench/teleop.json"):
        (tmp_path / stale).unlink(missing_ok=True)
    merged = apply_profile(tmp_path / "params.yaml", "smoke", tmp_path / "profiles")
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(merged, sort_keys=False))
    env = os.environ | {"PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    run = lambda *cmd: subprocess.run(cmd, cwd=tmp_path, env=env, check=True, capture_output=True, text=True)  # noqa: E731
    run("git", "init", "-q")
    dvc = str(Path(sys.executable).parent / "dvc")
    first = run(dvc, "repro")
    assert "Running stage 'grasp_check'" in first.stdout
    report = json.loads((tmp_path / "reports/sim/grasp_check.json").read_text())
    assert report["summary"]["objects"] == 6 and len(report["objects"]) == 6
    assert report["summary"]["sim_unstable"] == 0
    demos = json.loads((tmp_path / "reports/hand_demos/metrics.json").read_text())
    assert demos["episodes"] == 10 and demos["collection"]["collected"] == 10 and demos["rejected"]["episodes"] == 0
    assert (tmp_path / "data/hand_demos/meta/info.json").is_file() and (tmp_path / "models/tactile_ae/encoder.pt").is_file()
    lstm = json.loads((tmp_path / "reports/lstm_hand/metrics.json").read_text())
    assert {"lstm/hand_train", "force_adaptive/unseen", "hand_teleop/unseen"} <= set(lstm["summary"])
    assert (tmp_path / "reports/lstm_hand/success.png").stat().st_size > 1000
    teleop = json.loads((tmp_path / "reports/teleop_demo/metrics.json").read_text())
    assert set(teleop["variants"]) == {"shared", "full"} and teleop["variants"]["shared"]["success"]["trials"] == 2
    assert all(v["rejected"]["episodes"] == 0 for v in teleop["variants"].values())
    assert teleop["mcap_roundtrip"]["shared"]["identical"] == 2 and "simulated operator model" in teleop["operator_time"]["source"]
    assert len(list((tmp_path / "data/teleop_demo/logs").glob("*.mcap"))) == 4
    assert (tmp_path / "data/teleop_demo/shared_autonomy/meta/info.json").is_file()
    assert json.loads((tmp_path / "reports/bench/teleop.json").read_text())["ik_solve"]["n"] > 0
    bench = json.loads((tmp_path / "reports/bench/sim.json").read_text())
    assert bench["results"]["handheld_holding"]["ticks_per_s_tactile_on"] > 0
    second = run(dvc, "repro")
    assert "Running stage" not in second.stdout  # nothing changed: nothing runs
    shown = run(dvc, "metrics", "show", "--json")
    assert "reports/sim/grasp_check.json" in shown.stdout


def test_profile_rejects_unknown_keys(tmp_path):
    (tmp_path / "bad.yaml").write_text("sim:\n  substepz: 3\n")
    with pytest.raises(Exception, match="bad.yaml: profile sets unknown key 'sim.substepz'"):
        apply_profile(ROOT / "params.yaml", "bad", tmp_path)
