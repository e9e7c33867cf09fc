# The dexcopilot DAG. Each stage: `python -m stages.<name>` reads its params section(s).
stages:
  objects:
    cmd: python -m stages.objects
    deps:
      - pipeline/sim/objects.py
      - pipeline/sim/object_kinds.py
      - pipeline/sim/object_geometry.py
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
      - pipeline/sim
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
      - pipeline/sim
      - pipeline/control
      - pipeline/teleop
      - pipeline/rollout
      - pipeline/data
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
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_ae_train.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/hand_configs.py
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
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/lstm_hand_train.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/hand_configs.py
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
      - pipeline/sim
      - pipeline/control
      - pipeline/teleop
      - pipeline/rollout
      - pipeline/eval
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
      - pipeline/sim
      - benchmarks/sim.py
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
      - pipeline/sim
      - pipeline/control
      - pipeline/teleop
      - pipeline/rollout
      - pipeline/data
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
      - pipeline/control
      - pipeline/teleop
      - pipeline/sim
      - benchmarks/teleop.py
    params:
      - teleop
    metrics:
      - reports/bench/teleop.json:
          cache: false

  bench_policy:
    cmd: python -m benchmarks.policy
    deps:
      - pipeline/policies
      - benchmarks/policy.py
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
