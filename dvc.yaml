# The dexcopilot DAG. Each stage: `python -m stages.<name>` reads its params section(s).
# deps list every project module a stage can run (tests/test_dvc_deps.py checks it: its failure
# names the files to add); outputs are the paths of pipeline/paths.py.
stages:
  objects:
    cmd: python -m stages.objects
    deps:
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/errors.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/seeding.py
      - pipeline/sim
      - stages/__init__.py
      - stages/_common.py
      - stages/objects.py
    params:
      - seed
      - objects
    outs:
      - data/objects/catalog.parquet
    metrics:
      - reports/objects/summary.json:
          cache: false

  grasp_check:
    cmd: python -m stages.grasp_check
    deps:
      - data/objects/catalog.parquet
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/parallel.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
      - stages/__init__.py
      - stages/_common.py
      - stages/grasp_check.py
    params:
      - seed
      - sim
      - grasp_check
    metrics:
      - reports/sim/grasp_check.json:
          cache: false

  hand_demos:
    cmd: python -m stages.hand_demos
    deps:
      - data/objects/catalog.parquet
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/eval
      - pipeline/operators
      - pipeline/parallel.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/reports
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
      - pipeline/teleop
      - stages/__init__.py
      - stages/_common.py
      - stages/hand_demos.py
    params:
      - seed
      - sim
      - hand_demos
    outs:
      - data/hand_demos
    metrics:
      - reports/hand_demos/metrics.json:
          cache: false

  tactile_ae:
    cmd: python -m stages.tactile_ae
    deps:
      - data/hand_demos
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/read.py
      - pipeline/data/schema.py
      - pipeline/errors.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_ae_train.py
      - pipeline/policies/training.py
      - pipeline/seeding.py
      - pipeline/sim
      - stages/__init__.py
      - stages/_common.py
      - stages/tactile_ae.py
    params:
      - seed
      - tactile_ae
    outs:
      - models/tactile_ae
    metrics:
      - reports/tactile_ae/metrics.json:
          cache: false
    plots:
      - reports/tactile_ae/curve.csv:
          cache: false

  lstm_hand:
    cmd: python -m stages.lstm_hand
    deps:
      - data/hand_demos
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/read.py
      - pipeline/data/schema.py
      - pipeline/errors.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/lstm_hand_train.py
      - pipeline/policies/training.py
      - pipeline/seeding.py
      - pipeline/sim
      - stages/__init__.py
      - stages/_common.py
      - stages/lstm_hand.py
    params:
      - seed
      - lstm_hand
    outs:
      - models/lstm_hand
    metrics:
      - reports/lstm_hand/train_metrics.json:
          cache: false
    plots:
      - reports/lstm_hand/curve.csv:
          cache: false

  lstm_hand_eval:
    cmd: python -m stages.lstm_hand_eval
    deps:
      - data/objects/catalog.parquet
      - models/lstm_hand
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/eval
      - pipeline/operators
      - pipeline/parallel.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/reports
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
      - pipeline/teleop
      - stages/__init__.py
      - stages/_common.py
      - stages/lstm_hand_eval.py
    params:
      - seed
      - sim
      - hand_demos
      - lstm_hand_eval
    metrics:
      - reports/lstm_hand/metrics.json:
          cache: false
    plots:
      - reports/lstm_hand/success.png:
          cache: false

  bench_sim:
    cmd: python -m benchmarks.sim
    deps:
      - data/objects/catalog.parquet
      - reports/sim/grasp_check.json
      - benchmarks/__init__.py
      - benchmarks/sim.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/parallel.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
    params:
      - sim
      - bench
    metrics:
      - reports/bench/sim.json:
          cache: false

  teleop_demo:
    cmd: python -m stages.teleop_demo
    deps:
      - data/objects/catalog.parquet
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/mcap_convert.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/eval
      - pipeline/operators
      - pipeline/parallel.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/reports
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sessionlog
      - pipeline/sim
      - pipeline/teleop
      - stages/__init__.py
      - stages/_common.py
      - stages/teleop_demo.py
    params:
      - seed
      - sim
      - hand_demos
      - teleop
      - teleop_demo
      - operator_model
    outs:
      - data/teleop_demo
    metrics:
      - reports/teleop_demo/metrics.json:
          cache: false
    plots:
      - reports/teleop_demo/success.png:
          cache: false

  bench_teleop:
    cmd: python -m benchmarks.teleop
    deps:
      - benchmarks/__init__.py
      - benchmarks/sim.py
      - benchmarks/teleop.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/operators
      - pipeline/parallel.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
      - pipeline/teleop
    params:
      - teleop
    metrics:
      - reports/bench/teleop.json:
          cache: false

  bench_policy:
    cmd: python -m benchmarks.policy
    deps:
      - benchmarks/__init__.py
      - benchmarks/policy.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/data/__init__.py
      - pipeline/data/schema.py
      - pipeline/errors.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla
      - pipeline/policies/train.py
      - pipeline/policies/training.py
      - pipeline/seeding.py
    metrics:
      - reports/bench/policy.json:
          cache: false

# How the curves are drawn by `dvc plots show` / `dvc plots diff`.
plots:
  - reports/tactile_ae/curve.csv:
      x: step
      y: [train_loss, val_loss]
  - reports/lstm_hand/curve.csv:
      x: step
      y: [train_loss, val_loss]
