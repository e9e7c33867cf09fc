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


@pytest.mark.dag
@pytest.mark.timeout(1500)  # about 4 min on an unloaded machine of this kind, 10 on a slow spell (probe 4.6 us)
def test_dvc_repro_smoke_profile(tmp_path):
    _copy_repo(tmp_path)
    shutil.rmtree(tmp_path / "reports")  # every report must come from this run
    merged = apply_profile(tmp_path / "params.yaml", "smoke", tmp_path / "profiles")
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(merged, sort_keys=False))
    env = os.environ | {"PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    run = lambda *cmd: subprocess.run(cmd, cwd=tmp_path, env=env, check=True, capture_output=True, text=True)  # noqa: E731
    read = lambda p: json.loads((tmp_path / p).read_text())  # noqa: E731
    run("git", "init", "-q")
    dvc = str(Path(sys.executable).parent / "dvc")
    first = run(dvc, "repro")
    assert "Running stage 'grasp_check'" in first.stdout
    report = read("reports/grasp_check/report.json")
    assert report["summary"]["objects"] == 6 and len(report["objects"]) == 6
    assert report["summary"]["sim_unstable"] == 0
    assert read("reports/grasp_check/metrics.json") == {"summary": {k: report["summary"][k] for k in ("held_fraction", "sim_unstable")}}
    demos = read("reports/hand_demos/report.json")
    assert demos["episodes"] == 10 and demos["collection"]["collected"] == 10 and demos["rejected"]["episodes"] == 0
    assert (tmp_path / "data/hand_demos/meta/info.json").is_file() and (tmp_path / "models/tactile_ae/encoder.pt").is_file()
    lstm = read("reports/lstm_hand_eval/report.json")
    assert {"lstm/hand_train", "force_adaptive/unseen", "hand_teleop/unseen"} <= set(lstm["summary"])
    assert (tmp_path / "reports/lstm_hand_eval/success.png").stat().st_size > 1000
    teleop = read("reports/teleop_demo/report.json")
    assert set(teleop["variants"]) == {"shared", "full"} and teleop["variants"]["shared"]["success"]["trials"] == 2
    assert all(v["rejected"]["episodes"] == 0 for v in teleop["variants"].values())
    assert teleop["mcap_roundtrip"]["shared"]["identical"] == 2 and "simulated operator model" in teleop["operator_time"]["source"]
    assert len(list((tmp_path / "data/teleop_demo/logs").glob("*.mcap"))) == 4
    assert (tmp_path / "data/teleop_demo/shared_autonomy/meta/info.json").is_file()
    vla = read("reports/hand_vla/report.json")
    variants = {"vla_none", "vla_force", "vla_force_spatial", "vla_force_spatial_scratch", "vla_force_spatial_full"}
    assert set(vla["policies"]) == variants | {"lstm", "force_adaptive"}
    assert (vla["clutter"]["trials_per_policy"], vla["occlusion"]["trials_per_policy"]) == (3, 1)
    assert vla["policies"]["lstm"]["triggered"] and not vla["policies"]["vla_force_spatial"]["triggered"]
    assert (tmp_path / "reports/hand_vla/success.png").stat().st_size > 1000
    assert (tmp_path / "models/hand_vla/force_spatial/pretrained_model/model.safetensors").is_file()
    assert read("reports/hand_vla/train/force_spatial_scratch/report.json")["kept_step"] in (2, 4)
    sft, full = (read(f"reports/hand_vla/train/{v}/report.json") for v in ("force_spatial", "force_spatial_full"))
    assert sft["sft_path"] and sft["data_path"] == "image_tokens" and not full["sft_path"] and sft["init_tensors"]["loaded"] > 50
    cross = read("reports/crosssim_eval/report.json")
    assert set(cross["summary"]) == {"force_adaptive", "lstm", "vla_force_spatial"}
    assert set(cross["summary"]["vla_force_spatial"]["success"]) == {"mujoco", "pybullet", "pybullet_mujoco_images"}
    assert set(cross["summary"]["lstm"]["success"]) == {"mujoco", "pybullet"} and cross["summary"]["lstm"]["success"]["pybullet"]["trials"] == 2
    same = cross["mujoco_reproduces_hand_vla_eval"]
    assert same["compared"] == 6 and same["identical"] == 6, same  # the MuJoCo runs are hand_vla_eval's trials, reproduced field for field
    assert (tmp_path / "reports/crosssim_eval/transfer.png").stat().st_size > 1000
    base = read("reports/base_data/report.json")
    assert set(base["embodiments"]) == {"handheld_xhand", "arm_xhand", "handheld_coupled6"} and base["attempts"] == 4
    assert read("reports/base_model/report.json")["layout_width"] == 18
    sa = read("reports/sa_demos/report.json")
    assert sa["attempts"]["shared"]["kept"] >= 1 and set(sa["replay_gate"]) >= {"joint_abs", "ee_delta", "gate"}
    assert read("reports/pi_uni_data/report.json")["action_space"] == "ee_delta"
    assert set(read("reports/pi_uni_privileged/report.json")["by_action_space"]["policies"]) == {"joint_abs", "joint_delta", "ee_delta"}
    for variant in ("uni_origin", "uni_enhance"):
        assert read(f"reports/pi_uni/train/{variant}/report.json")["selection"]["kept_step"] in (2, 4)
    uni = read("reports/pi_uni/report.json")
    assert set(uni["main"]["policies"]) == {"uni_origin", "uni_enhance", "privileged_state", "scripted_expert"}
    assert uni["main"]["policies"]["uni_enhance"]["success"]["trials"] == 2 and uni["occlusion"]["policies"]["uni_origin"]["success"]["trials"] == 1
    assert (tmp_path / "reports/pi_uni/success.png").stat().st_size > 1000
    assert read("reports/hand_vla_features/report.json")["frames"] == read("reports/hand_vla_demos/report.json")["frames"]
    assert not (tmp_path / "reports/bench/sim.json").exists()  # the product DAG runs no benchmark
    run(dvc, "repro", "benchmarks/dvc.yaml")
    assert read("reports/bench/teleop.json")["ik_solve"]["n"] > 0
    assert read("reports/bench/sim.json")["results"]["handheld_holding"]["ticks_per_s_tactile_on"] > 0
    assert read("reports/bench/parallel.json")["collection"]["local_2_workers"]["episodes"] == 4
    dag = read("reports/bench/dag.json")
    assert dag["stages_without_time"] == [] and set(dag["stages"]) >= {"objects", "teleop_demo", "pi_uni_eval"} and "bench_sim" not in dag["stages"]
    assert dag["total_wall_time_s"] == pytest.approx(sum(s["wall_time_s"] for s in dag["stages"].values()), abs=0.2)
    summary = read("reports/summary.json")
    rows = {r["key"]: r for t in summary["tables"] for r in t["rows"]}
    assert rows["collection_rate.main_shared"]["ours"]["n"] == 2 and rows["dexgrasp_vla.clutter"]["ours"]["n"] == 3
    assert rows["pi_uni.overall"]["ours"]["n"] == 2 and rows["enhancement.occluded_enhance"]["ours"]["n"] == 1
    assert "| missing |" in (tmp_path / "reports/summary.md").read_text() and (tmp_path / "reports/summary.png").stat().st_size > 10_000
    second = run(dvc, "repro")
    assert "Running stage" not in second.stdout  # nothing changed: nothing runs
    shown = json.loads(run(dvc, "metrics", "show", "--json").stdout)
    columns = [leaf for rev in shown.values() for f in rev["data"].values() for leaf in _leaves(f["data"])]
    assert "reports/grasp_check/metrics.json" in next(iter(shown.values()))["data"]
    assert len(columns) <= 85, f"{len(columns)} metric columns: declare headline figures only"  # 34 stages (29 product, 5 benchmarks), ~2.5 each


def _leaves(d: dict, prefix: str = "") -> list[str]:
    return [x for k, v in d.items() for x in (_leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else [f"{prefix}{k}"])]


def test_profile_rejects_unknown_keys(tmp_path):
    (tmp_path / "bad.yaml").write_text("sim:\n  substepz: 3\n")
    with pytest.raises(Exception, match="bad.yaml: profile sets unknown key 'sim.substepz'"):
        apply_profile(ROOT / "params.yaml", "bad", tmp_path)
