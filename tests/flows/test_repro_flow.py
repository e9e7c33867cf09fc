"""The repro flow runs DVC in a repository (repro, or an experiment with params set), reports the
metrics that changed against HEAD, fails with the command's output, and serves on a schedule."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from pipeline.errors import ConfigError
from pipeline.flows import repro as flow_module

SCRIPT = "import json, yaml\nn = yaml.safe_load(open('params.yaml'))['n']\njson.dump({'square': n * n}, open('m.json', 'w'))\n"
STAGE = """stages:
  square:
    cmd: python square.py
    deps: [square.py]
    params: [n]
    metrics: [{m.json: {cache: false}}]
"""


@pytest.fixture
def repo(tmp_path: Path) -> Path:
    (tmp_path / "dvc.yaml").write_text(STAGE)
    (tmp_path / "square.py").write_text(SCRIPT)
    (tmp_path / "params.yaml").write_text("n: 3\n")
    for cmd in (["git", "init", "-q"], ["dvc", "init", "-q"], ["dvc", "config", "core.site_cache_dir", ".dvc/site_cache"],
                ["dvc", "config", "core.analytics", "false"], ["dvc", "repro", "-q"], ["git", "add", "-A"],
                ["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "n=3"]):  # fmt: skip
        subprocess.run(cmd, cwd=tmp_path, check=True, capture_output=True)
    return tmp_path


def test_an_experiment_with_a_param_set_reports_the_changed_metric(repo):
    result = flow_module.repro(set_params=["n=4"], root=str(repo))
    assert result["command"] == ["dvc", "exp", "run", "-S", "n=4"]
    assert result["metrics_diff"]["m.json"]["square"] == {"old": 9, "new": 16, "diff": 7}
    assert "| m.json | square | 9 | 16 | 7 |" in flow_module.markdown(result["metrics_diff"])


def test_a_failing_stage_fails_the_flow_with_its_output(repo):
    (repo / "square.py").write_text(SCRIPT.replace("n * n", "n / 0"))
    with pytest.raises(flow_module.DvcError, match="ZeroDivisionError"):
        flow_module.repro(root=str(repo))


def test_malformed_params_and_the_schedule():
    with pytest.raises(ConfigError, match="key=value"):
        flow_module.dvc_args([], ["hand_vla_eval.workers"])
    d = flow_module.deployment("nightly", "0 3 * * *", targets=["hand_vla_eval"])
    assert d.schedules[0].schedule.cron == "0 3 * * *"
    assert d.parameters == {"targets": ["hand_vla_eval"], "set_params": [], "root": "."}
