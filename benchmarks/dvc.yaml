# The benchmarks: `dvc repro benchmarks/dvc.yaml` (after, or with, the product DAG at the root).
# Each stage runs from the repository root (wdir: ..) and writes JSON under reports/bench/.
stages:
  bench_sim:
    wdir: ..
    cmd: python -m benchmarks.sim
    deps:
      - data/objects/catalog.parquet
      - reports/grasp_check/report.json
      - benchmarks/__init__.py
      - benchmarks/probe.py
      - benchmarks/sim.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/schema.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
    params:
      - sim
      - bench.ticks
      - bench.repeats
    outs:
      - reports/bench/sim.json:
          cache: false
    metrics:
      - reports/bench/sim.metrics.json:
          cache: false

  bench_teleop:
    wdir: ..
    cmd: python -m benchmarks.teleop
    deps:
      - benchmarks/__init__.py
      - benchmarks/probe.py
      - benchmarks/teleop.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/operators
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_features.py
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
      - pipeline/teleop
    params:
      - teleop
    outs:
      - reports/bench/teleop.json:
          cache: false
    metrics:
      - reports/bench/teleop.metrics.json:
          cache: false

  bench_policy:
    wdir: ..
    cmd: python -m benchmarks.policy
    deps:
      - pipeline/data/hf_features.py
      - pipeline/data/read.py
      - pipeline/params.py
      - benchmarks/__init__.py
      - benchmarks/policy.py
      - benchmarks/probe.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/data/__init__.py
      - pipeline/data/derive.py
      - pipeline/data/episodes.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/frame_cache.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_dataset.py
      - pipeline/policies/tactile_features.py
      - pipeline/policies/train.py
      - pipeline/policies/training.py
      - pipeline/seeding.py
      - pipeline/sim/__init__.py
      - pipeline/sim/hands/__init__.py
      - pipeline/sim/hands/coupled_constants.py
      - pipeline/sim/hands/spec.py
      - pipeline/sim/hands/xhand_constants.py
    params:
      - bench.policy_iters
      - bench.policy_e2e_steps
      - bench.policy_rounds
      - hand_vla.dropout
      - pi_uni.dropout
    outs:
      - reports/bench/policy.json:
          cache: false
    metrics:
      - reports/bench/policy.metrics.json:
          cache: false

  bench_parallel:
    wdir: ..
    cmd: python -m benchmarks.parallel
    deps:
      - data/objects/catalog.parquet
      - benchmarks/__init__.py
      - benchmarks/parallel.py
      - benchmarks/probe.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/operators
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_features.py
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
      - pipeline/teleop
    params:
      - seed
      - sim
      - hand_demos
      - bench.parallel_episodes
      - bench.parallel_tasks
      - bench.parallel_rounds
    outs:
      - reports/bench/parallel.json:
          cache: false
    metrics:
      - reports/bench/parallel.metrics.json:
          cache: false

  bench_session_logs:
    wdir: ..
    cmd: python -m benchmarks.session_logs
    deps:
      - pipeline/data/hf_features.py
      - data/objects/catalog.parquet
      - benchmarks/__init__.py
      - benchmarks/probe.py
      - benchmarks/session_logs.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/mcap_convert.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/operators
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_features.py
      - pipeline/reports/__init__.py
      - pipeline/reports/collection.py
      - pipeline/reports/success.py
      - pipeline/reports/teleop_demo.py
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sessionlog
      - pipeline/sim
      - pipeline/teleop
    params:
      - seed
      - sim
      - hand_demos
      - teleop
      - teleop_demo
      - bench.session_logs
    outs:
      - reports/bench/session_logs.json:
          cache: false
    metrics:
      - reports/bench/session_logs.metrics.json:
          cache: false
