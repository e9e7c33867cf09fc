from pathlib import Path

import pytest
import yaml

from pipeline.config import Params
from pipeline.errors import ConfigError
from pipeline.params import load_params

ROOT = Path(__file__).resolve().parents[1]


def _write(tmp_path: Path, data) -> Path:
    p = tmp_path / "params.yaml"
    p.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return p


def _defaults() -> dict:
    return yaml.safe_load((ROOT / "params.yaml").read_text())


def test_default_params_load():
    params = load_params(ROOT / "params.yaml")
    assert isinstance(params, Params)
    assert params.sim.timestep == pytest.approx(1 / 480)
    assert params.objects.n_hand_train == 60 and params.objects.n_arm_train == 20
    assert isinstance(params.sim.cameras, tuple)


def test_unknown_key_names_file_and_key(tmp_path):
    raw = _defaults()
    raw["sim"]["substepz"] = 3
    with pytest.raises(ConfigError, match=r"params.yaml: unknown key 'sim.substepz'"):
        load_params(_write(tmp_path, raw))


def test_missing_key_names_key_and_type(tmp_path):
    raw = _defaults()
    del raw["objects"]["n_unseen"]
    with pytest.raises(ConfigError, match=r"missing key 'objects.n_unseen' \(int\)"):
        load_params(_write(tmp_path, raw))


def test_wrong_type_names_expected_type(tmp_path):
    raw = _defaults()
    raw["sim"]["substeps"] = "sixteen"
    with pytest.raises(ConfigError, match=r"key 'sim.substeps': expected int, got 'sixteen'"):
        load_params(_write(tmp_path, raw))
    raw = _defaults()
    raw["objects"]["mass_range_kg"] = [0.02]
    with pytest.raises(ConfigError, match=r"objects.mass_range_kg"):
        load_params(_write(tmp_path, raw))


def test_bad_value_and_bad_yaml(tmp_path):
    raw = _defaults()
    raw["sim"]["control_hz"] = -1
    with pytest.raises(ConfigError, match="sim.control_hz"):
        load_params(_write(tmp_path, raw))
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_params(_write(tmp_path, "sim: [unclosed"))
    with pytest.raises(ConfigError, match="params file not found"):
        load_params(tmp_path / "nope.yaml")


def test_stage_reports_a_bad_params_file_and_writes_nothing(tmp_path):
    import subprocess
    import sys

    raw = _defaults()
    raw["objects"]["n_unseen"] = "thirty"
    bad = _write(tmp_path, raw)
    out = tmp_path / "out"
    out.mkdir()
    run = subprocess.run([sys.executable, "-m", "stages.objects", "--params", str(bad)], cwd=out, capture_output=True, text=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert run.returncode != 0
    assert "key 'objects.n_unseen': expected int, got 'thirty'" in run.stderr
    assert not any(out.iterdir())


def test_pi_uni_dropout_reaches_the_policy_config(tmp_path):
    from pipeline.policies.pi_uni import policy_config

    raw = _defaults()
    assert raw["pi_uni"]["dropout"] == 0.0  # params.yaml replaces DexVLA's 0.05
    raw["pi_uni"]["dropout"] = 0.1
    assert policy_config(load_params(_write(tmp_path, raw)).pi_uni, "uni_enhance", {}).dropout == 0.1
    raw["pi_uni"]["dropout"] = -0.1
    with pytest.raises(ConfigError, match=r"pi_uni.dropout"):
        load_params(_write(tmp_path, raw))


def test_pi_uni_keypoints_need_a_trained_encoder(tmp_path):
    from pipeline.policies.pi_uni import policy_config

    raw = _defaults()
    raw["pi_uni"] |= {"vision_keypoints": 8, "freeze_vision": False}
    assert policy_config(load_params(_write(tmp_path, raw)).pi_uni, "uni_enhance", {}).vision_keypoints == 8
    raw["pi_uni"]["freeze_vision"] = True
    with pytest.raises(ConfigError, match=r"pi_uni.vision_keypoints.*freeze_vision: false"):
        load_params(_write(tmp_path, raw))


def test_the_base_model_config_is_the_stages_with_dexvlas_dropout_unless_a_study_sets_one(tmp_path):
    from pipeline.policies.base_model import base_model_config
    from pipeline.policies.dexvla import DexVLAConfig

    raw = _defaults()
    raw["base_model"]["lr"] = 1e-4
    params = load_params(_write(tmp_path, raw))
    config = base_model_config(params)
    assert (config.cameras, config.tactile, config.optimizer_lr, config.scheduler_decay_steps) == (None, "none", 1e-4, params.base_model.steps)
    assert config.dropout == DexVLAConfig().dropout == 0.05  # the stage keeps DexVLA's default (benchmarks/base_dropout.py)
    assert base_model_config(params, dropout=0.0).dropout == 0.0


def test_a_hand_vla_from_a_study_base_reads_that_bases_layout(tmp_path):
    from pipeline.policies.hand_vla import hand_vla_config

    params = load_params(_write(tmp_path, _defaults()))
    with pytest.raises(ConfigError, match=str(tmp_path / "nowhere")):
        hand_vla_config(params, "force_spatial", base=tmp_path / "nowhere")  # the base given, not the DAG's


def test_hand_vla_dropout_reaches_the_policy_config(tmp_path):
    from pipeline.policies.hand_vla import hand_vla_config

    raw = _defaults()
    raw["hand_vla"]["dropout"] = 0.1
    params = load_params(_write(tmp_path, raw))
    config, init, sft, _ = hand_vla_config(params, "force_spatial_scratch")  # scratch: no base model needed
    assert (config.dropout, init, sft) == (0.1, "scratch", False)
    assert hand_vla_config(params, "force_spatial_scratch", dropout=0.0)[0].dropout == 0.0  # a study's override wins
    raw["hand_vla"]["dropout"] = 1.0
    with pytest.raises(ConfigError, match=r"hand_vla.dropout"):
        load_params(_write(tmp_path, raw))
