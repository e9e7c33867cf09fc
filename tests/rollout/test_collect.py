"""Collection resumes: finished episodes are kept, changed ones are redone, the rest is collected."""

from dataclasses import replace
from functools import partial

from pipeline.config import HandDemosConfig, SimConfig
from pipeline.data.episodes import EpisodeStore
from pipeline.data.recording import hand_demos_schema_for
from pipeline.rollout.collect import collect
from pipeline.rollout.hand_demo import hand_demo_episode, plan_hand_demos
from pipeline.sim.hand import hand_spec


def test_interrupted_collection_resumes(tmp_path, monkeypatch, catalog):
    from pipeline.sim.objects import save_catalog

    monkeypatch.chdir(tmp_path)
    save_catalog(catalog.df, tmp_path / "data/objects/catalog.parquet")
    specs = plan_hand_demos(HandDemosConfig(n_controller=2, n_teleop=2), catalog, seed=0)
    store = EpisodeStore(tmp_path / "staging", hand_demos_schema_for(hand_spec("xhand")))
    worker = partial(hand_demo_episode, SimConfig(), tmp_path / "data/objects/catalog.parquet")
    first = collect(store, specs[:2], worker, workers=2, desc="first")  # the run that was interrupted
    assert first == {"planned": 2, "reused": 0, "collected": 2, "rejected": 0, "repaired": 0}
    before = (tmp_path / "staging/episode_000000.npz").stat().st_mtime_ns
    (tmp_path / "staging/episode_000003.npz.tmp").write_bytes(b"half-written")  # a crash mid-write
    changed = [specs[0], replace(specs[1], object=specs[2].object), *specs[2:]]
    second = collect(store, changed, worker, workers=2, desc="resume")
    assert second == {"planned": 4, "reused": 1, "collected": 3, "rejected": 0, "repaired": 0}
    assert (tmp_path / "staging/episode_000000.npz").stat().st_mtime_ns == before  # kept, not redone
    assert store.done_indices() == [0, 1, 2, 3] and store.meta(1).object_name == specs[2].object
    assert not list((tmp_path / "staging").glob("*.tmp"))
