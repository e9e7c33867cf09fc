"""Item 8: bad input gets one `error:` line naming the file, key or value, never a traceback; a stray
datagram cannot stall the arm."""

from __future__ import annotations

import numpy as np
import yaml

from faults import run
from pipeline.teleop.endpoint import UDPPoseEndpoint, encode
from pipeline.teleop.messages import Buttons, VRSample


def _params(project, **sections) -> None:
    raw = yaml.safe_load((project / "params.yaml").read_text())
    for section, values in sections.items():
        raw[section].update(values)
    (project / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))


def test_an_unknown_hand_is_one_error_line(project):
    _params(project, sim={"hand": "xhandd"}, hand_demos={"n_controller": 1, "n_teleop": 0})
    r = run(["-m", "stages.hand_demos"], project)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1] == "error: unknown hand 'xhandd'; known hands: coupled6, xhand"


def test_a_benchmark_with_a_bad_params_file_is_one_error_line(project):
    _params(project, bench={"ticks": "many"})
    r = run(["-m", "benchmarks.sim", "params.yaml"], project)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "key 'bench.ticks': expected int, got 'many'" in r.stderr


def test_a_truncated_dataset_parquet_is_named(project, tmp_path):
    from pipeline.data.episodes import EpisodeMeta, EpisodeStore
    from pipeline.data.publish import publish_dataset
    from pipeline.data.recording import hand_demos_schema_for
    from pipeline.paths import HAND_DEMOS
    from pipeline.sim.hand import hand_spec

    schema = hand_demos_schema_for(hand_spec("xhand"))
    store = EpisodeStore(tmp_path / "staging", schema)
    gen = np.random.default_rng(0)
    for i in range(2):
        frames = {f.key: gen.normal(size=(20, *f.shape)).astype(np.float32) for f in schema.features if f.dtype == "float32"}
        frames["provenance.hand_source"] = np.zeros((20, 1), np.int64)
        store.put(EpisodeMeta(index=i, source="controller", task="grasp", object_name="x", seed=i, success=True), frames)
    publish_dataset(store, type(HAND_DEMOS)(str(project / HAND_DEMOS.root), HAND_DEMOS.repo_id, ""), schema, 30, {}, progress=False)
    parquet = next((project / HAND_DEMOS.root / "data").rglob("*.parquet"))
    parquet.write_bytes(parquet.read_bytes()[:1000])
    r = run(["-m", "stages.tactile_ae"], project)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and str(parquet.relative_to(project)) in last and "dvc checkout" in last


def test_a_stray_huge_seq_does_not_stall_the_stream():
    with UDPPoseEndpoint(stale_s=0.1) as endpoint:
        pose, now = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0]), 100.0
        def send(seq: int, t: float) -> bool:
            return endpoint.handle(encode(VRSample(t=t, seq=seq, pose=pose, buttons=Buttons(engage=True))), received_at=t)

        assert send(1, now) and send(2, now + 0.011)
        assert not send(2**63 - 1, now + 0.02)  # a stray datagram far ahead of the live stream
        assert send(3, now + 0.022)  # the real stream goes on at once, not after a resync
        assert endpoint.stats()["out_of_order"] == 1
