"""Prefect flows: the pipeline's work as Prefect runs, on the same backend as the stages' pool.

- `repro` (`python -m pipeline.flows.repro`): run DVC stages (`dvc repro`, or `dvc exp run -S ...` with
  params set) as a Prefect flow, and serve it on a schedule (`--serve --cron`); the corrective rounds
  are scheduled this way.
- `evaluate` (`python -m pipeline.flows.evaluate`): closed-loop trials of hand policies on the
  `hand_vla_eval` plan, one Prefect task per trial, outside DVC (a checkpoint you are iterating on).

Tasks run where params.yaml `parallel` points (`runners.task_runner`): the local process pool, or
prefect-dask's `DaskTaskRunner` on the same Dask cluster the stages use (docs/scale_out.md).
"""
