"""The same seeds give the same episodes whichever backend runs them: in this process, the local
process pool, or a Dask LocalCluster (each episode is a function of its spec alone)."""

from __future__ import annotations

from functools import partial

import numpy as np

from pipeline.config import HandDemosConfig, ParallelConfig, SimConfig
from pipeline.data.episodes import EpisodeStore
from pipeline.data.recording import hand_demos_schema_for
from pipeline.parallel import backend, map_ordered
from pipeline.rollout.collect import collect
from pipeline.rollout.hand_demo import hand_demo_episode, plan_hand_demos
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import save_catalog


def test_serial_local_pool_and_dask_give_the_same_dataset(tmp_path, catalog):
    save_catalog(catalog.df, tmp_path / "catalog.parquet")
    specs = plan_hand_demos(HandDemosConfig(n_controller=2, n_teleop=2), catalog, seed=0)
    worker = partial(hand_demo_episode, SimConfig(), tmp_path / "catalog.parquet")
    schema = hand_demos_schema_for(hand_spec("xhand"))
    runs = {"serial": (ParallelConfig(), 1), "local": (ParallelConfig(), 2), "dask": (ParallelConfig(backend="dask"), 2)}
    stores = {}
    for name, (cfg, workers) in runs.items():
        stores[name] = EpisodeStore(tmp_path / name, schema)
        with backend(cfg):
            assert collect(stores[name], specs, worker, workers, name)["collected"] == 4
    reference = [stores["serial"].load(i) for i in range(4)]
    for name in ("local", "dask"):
        for ref, ep in zip(reference, (stores[name].load(i) for i in range(4))):
            assert ep.meta == ref.meta, name
            for key, value in ref.frames.items():
                np.testing.assert_array_equal(ep.frames[key], value, err_msg=f"{name}: {key}")


def test_dask_keeps_input_order_in_map_ordered():
    with backend(ParallelConfig(backend="dask")):
        assert map_ordered(abs, [-3, 2, -1, 0], 2, desc="abs", progress=False) == [3, 2, 1, 0]
