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

  bench_policy:
    cmd: python -m benchmarks.policy
    deps:
      - pipeline/policies
      - benchmarks/policy.py
    metrics:
      - reports/bench/policy.json:
          cache: false
