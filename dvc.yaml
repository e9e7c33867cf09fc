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
      - pipeline/parallel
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
      - reports/objects/report.json:
          cache: false
    metrics:
      - reports/objects/metrics.json:
          cache: false

  grasp_check:
    cmd: python -m stages.grasp_check
    deps:
      - data/objects/catalog.parquet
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
      - stages/__init__.py
      - stages/_common.py
      - stages/grasp_check.py
    params:
      - seed
      - sim
      - grasp_check
    outs:
      - reports/grasp_check/report.json:
          cache: false
    metrics:
      - reports/grasp_check/metrics.json:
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
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/eval/__init__.py
      - pipeline/eval/stats.py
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
      - reports/hand_demos/report.json:
          cache: false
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
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/read.py
      - pipeline/data/schema.py
      - pipeline/errors.py
      - pipeline/parallel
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
      - reports/tactile_ae/report.json:
          cache: false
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
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/read.py
      - pipeline/data/schema.py
      - pipeline/errors.py
      - pipeline/parallel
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
      - reports/lstm_hand/report.json:
          cache: false
    metrics:
      - reports/lstm_hand/metrics.json:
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
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/eval/__init__.py
      - pipeline/eval/hand_grasp.py
      - pipeline/eval/stats.py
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
      - pipeline/reports/hand_grasp.py
      - pipeline/reports/success.py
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
    outs:
      - reports/lstm_hand_eval/report.json:
          cache: false
    metrics:
      - reports/lstm_hand_eval/metrics.json:
          cache: false
    plots:
      - reports/lstm_hand_eval/success.png:
          cache: false

  hand_vla_demos:
    cmd: python -m stages.hand_vla_demos
    deps:
      - data/objects/catalog.parquet
      - models/lstm_hand/policy.pt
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
      - pipeline/eval/__init__.py
      - pipeline/eval/stats.py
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
      - pipeline/rollout
      - pipeline/seeding.py
      - pipeline/sim
      - pipeline/teleop
      - stages/__init__.py
      - stages/_common.py
      - stages/hand_vla_demos.py
    params:
      - seed
      - sim
      - hand_demos
      - hand_vla_demos
    outs:
      - data/hand_vla_demos
      - reports/hand_vla_demos/report.json:
          cache: false
    metrics:
      - reports/hand_vla_demos/metrics.json:
          cache: false

  hand_vla_features:
    cmd: python -m stages.hand_vla_features
    deps:
      - pipeline/data/read.py
      - data/hand_vla_demos
      - models/tactile_ae/encoder.pt
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/data/__init__.py
      - pipeline/data/derive.py
      - pipeline/data/episodes.py
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_dataset.py
      - pipeline/policies/tactile_features.py
      - pipeline/seeding.py
      - pipeline/sim
      - stages/__init__.py
      - stages/_common.py
      - stages/hand_vla_features.py
    params:
      - sim.hand
    outs:
      - data/hand_vla_features
      - reports/hand_vla_features/report.json:
          cache: false
    metrics:
      - reports/hand_vla_features/metrics.json:
          cache: false

  base_data:
    cmd: python -m stages.base_data
    deps:
      - pipeline/teleop/noise.py
      - pipeline/sim/kinematics.py
      - pipeline/rollout/attempts.py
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
      - pipeline/eval/__init__.py
      - pipeline/eval/stats.py
      - pipeline/guard.py
      - pipeline/operators
      - pipeline/parallel/__init__.py
      - pipeline/parallel/dask.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla/__init__.py
      - pipeline/policies/dexvla/configuration_dexvla.py
      - pipeline/policies/dexvla/enhancement.py
      - pipeline/policies/dexvla/features.py
      - pipeline/policies/dexvla/flow_matching.py
      - pipeline/policies/dexvla/language.py
      - pipeline/policies/dexvla/modeling_dexvla.py
      - pipeline/policies/dexvla/processor_dexvla.py
      - pipeline/policies/dexvla/tactile_routing.py
      - pipeline/policies/dexvla/token_cache.py
      - pipeline/policies/dexvla/transformer.py
      - pipeline/policies/dexvla/vision.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_features.py
      - pipeline/reports/__init__.py
      - pipeline/reports/collection.py
      - pipeline/reports/success.py
      - pipeline/rollout/__init__.py
      - pipeline/rollout/base_data.py
      - pipeline/rollout/collect.py
      - pipeline/rollout/hand_demo.py
      - pipeline/rollout/hand_vla_demo.py
      - pipeline/rollout/pick_place.py
      - pipeline/seeding.py
      - pipeline/sessionlog/__init__.py
      - pipeline/sessionlog/format.py
      - pipeline/sessionlog/recorder.py
      - pipeline/sessionlog/schemas.py
      - pipeline/sessionlog/video.py
      - pipeline/sim/__init__.py
      - pipeline/sim/arm.py
      - pipeline/sim/cameras.py
      - pipeline/sim/contacts.py
      - pipeline/sim/env.py
      - pipeline/sim/hand.py
      - pipeline/sim/hands
      - pipeline/sim/health.py
      - pipeline/sim/object_geometry.py
      - pipeline/sim/object_kinds.py
      - pipeline/sim/objects.py
      - pipeline/sim/observation.py
      - pipeline/sim/physics.py
      - pipeline/sim/scenes.py
      - pipeline/sim/success.py
      - pipeline/sim/tactile.py
      - pipeline/sim/ur3e_constants.py
      - pipeline/sim/world.py
      - pipeline/teleop/__init__.py
      - pipeline/teleop/arm_slot.py
      - pipeline/teleop/copilot.py
      - pipeline/teleop/mapping.py
      - pipeline/teleop/messages.py
      - pipeline/teleop/session.py
      - data/objects/catalog.parquet
      - pipeline/__init__.py
      - stages/__init__.py
      - stages/_common.py
      - stages/base_data.py
    params:
      - seed
      - sim
      - objects
      - hand_demos
      - teleop
      - teleop_demo.operator_reaction_delay_s
      - teleop_demo.operator_mean_speed_m_s
      - teleop_demo.operator_overshoot
      - teleop_demo.operator_position_error_m
      - teleop_demo.operator_misjudge_prob
      - teleop_demo.operator_misjudge_m
      - teleop_demo.operator_tremor_m
      - teleop_demo.operator_tremor_hz
      - base_data
    outs:
      - data/base_data
      - reports/base_data/report.json:
          cache: false
    metrics:
      - reports/base_data/metrics.json:
          cache: false

  base_model:
    cmd: python -m stages.base_model
    deps:
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/data/__init__.py
      - pipeline/data/derive.py
      - pipeline/data/episodes.py
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/read.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/parallel/__init__.py
      - pipeline/parallel/dask.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/base_model.py
      - pipeline/policies/dexvla/__init__.py
      - pipeline/policies/dexvla/action_chunks.py
      - pipeline/policies/dexvla/configuration_dexvla.py
      - pipeline/policies/dexvla/enhancement.py
      - pipeline/policies/dexvla/features.py
      - pipeline/policies/dexvla/finetune.py
      - pipeline/policies/dexvla/flow_matching.py
      - pipeline/policies/dexvla/language.py
      - pipeline/policies/dexvla/modeling_dexvla.py
      - pipeline/policies/dexvla/processor_dexvla.py
      - pipeline/policies/dexvla/tactile_routing.py
      - pipeline/policies/dexvla/token_cache.py
      - pipeline/policies/dexvla/transformer.py
      - pipeline/policies/dexvla/vision.py
      - pipeline/policies/frame_cache.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/pretrain.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_dataset.py
      - pipeline/policies/tactile_features.py
      - pipeline/policies/train.py
      - pipeline/policies/training.py
      - pipeline/seeding.py
      - pipeline/sim/__init__.py
      - pipeline/sim/hands
      - pipeline/sim/ur3e_constants.py
      - data/base_data
      - pipeline/__init__.py
      - stages/__init__.py
      - stages/_common.py
      - stages/base_model.py
    params:
      - seed
      - base_data.hands
      - base_data.handheld_episodes
      - base_data.arm_episodes
      - base_model
    outs:
      - models/base_model
      - reports/base_model/report.json:
          cache: false
    metrics:
      - reports/base_model/metrics.json:
          cache: false
    plots:
      - reports/base_model/curve.csv:
          cache: false

  hand_vla:
    foreach: ${hand_vla.variants}
    do:
      cmd: python -m stages.hand_vla ${item}
      deps:
        - pipeline/data/hf_features.py
        - pipeline/data/read.py
        - pipeline/policies/pretrain.py
        - pipeline/sim/ur3e_constants.py
        - data/hand_vla_features
        - models/base_model/pretrained_model
        - models/tactile_ae/encoder.pt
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
        - pipeline/parallel
        - pipeline/params.py
        - pipeline/paths.py
        - pipeline/policies/__init__.py
        - pipeline/policies/dexvla
        - pipeline/policies/frame_cache.py
        - pipeline/policies/hand_data.py
        - pipeline/policies/hand_vla.py
        - pipeline/policies/tactile_ae.py
        - pipeline/policies/tactile_dataset.py
        - pipeline/policies/tactile_features.py
        - pipeline/policies/train.py
        - pipeline/policies/training.py
        - pipeline/seeding.py
        - pipeline/sim/__init__.py
        - pipeline/sim/hands
        - stages/__init__.py
        - stages/_common.py
        - stages/hand_vla.py
      params:
        - seed
        - hand_vla
      outs:
        - models/hand_vla/${item}
        - reports/hand_vla/train/${item}/report.json:
            cache: false
      metrics:
        - reports/hand_vla/train/${item}/metrics.json:
            cache: false
      plots:
        - reports/hand_vla/train/${item}/curve.csv:
            cache: false

  hand_vla_eval:
    cmd: python -m stages.hand_vla_eval
    deps:
      - data/objects/catalog.parquet
      - models/hand_vla
      - models/lstm_hand/policy.pt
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
      - pipeline/eval/__init__.py
      - pipeline/eval/hand_vla.py
      - pipeline/eval/hand_vla_plan.py
      - pipeline/eval/stats.py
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
      - pipeline/reports/hand_vla.py
      - pipeline/reports/success.py
      - pipeline/rollout/__init__.py
      - pipeline/rollout/collect.py
      - pipeline/rollout/hand_demo.py
      - pipeline/seeding.py
      - pipeline/sim
      - pipeline/teleop/__init__.py
      - pipeline/teleop/messages.py
      - stages/__init__.py
      - stages/_common.py
      - stages/hand_vla_eval.py
    params:
      - seed
      - sim
      - hand_demos
      - hand_vla.variants
      - hand_vla_eval
    outs:
      - reports/hand_vla/report.json:
          cache: false
      - reports/hand_vla/success.png:
          cache: false
    metrics:
      - reports/hand_vla/metrics.json:
          cache: false

  crosssim_eval:
    cmd: python -m stages.crosssim_eval
    deps:
      - data/objects/catalog.parquet
      - models/hand_vla
      - models/lstm_hand/policy.pt
      - pipeline/data/hf_features.py
      - reports/hand_vla/report.json
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/episodes.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/eval/__init__.py
      - pipeline/eval/hand_vla.py
      - pipeline/eval/hand_vla_plan.py
      - pipeline/eval/stats.py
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
      - pipeline/reports/success.py
      - pipeline/rollout/__init__.py
      - pipeline/rollout/collect.py
      - pipeline/rollout/hand_demo.py
      - pipeline/seeding.py
      - pipeline/sim
      - pipeline/teleop/__init__.py
      - pipeline/teleop/messages.py
      - stages/__init__.py
      - stages/_common.py
      - pipeline/crosssim
      - pipeline/eval/crosssim.py
      - pipeline/eval/transfer.py
      - pipeline/reports/crosssim.py
      - stages/crosssim_eval.py
    params:
      - seed
      - sim
      - hand_demos
      - hand_vla.variants
      - hand_vla_eval
      - crosssim_eval
    outs:
      - reports/crosssim_eval/report.json:
          cache: false
      - reports/crosssim_eval/transfer.png:
          cache: false
    metrics:
      - reports/crosssim_eval/metrics.json:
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
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/mcap_convert.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/guard.py
      - pipeline/eval/__init__.py
      - pipeline/eval/stats.py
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
      - reports/teleop_demo/report.json:
          cache: false
    metrics:
      - reports/teleop_demo/metrics.json:
          cache: false
    plots:
      - reports/teleop_demo/success.png:
          cache: false

  sa_demos:
    cmd: python -m stages.sa_demos
    deps:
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
      - pipeline/data/mcap_convert.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/eval/__init__.py
      - pipeline/eval/stats.py
      - pipeline/guard.py
      - pipeline/operators
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla/__init__.py
      - pipeline/policies/dexvla/configuration_dexvla.py
      - pipeline/policies/dexvla/enhancement.py
      - pipeline/policies/dexvla/features.py
      - pipeline/policies/dexvla/flow_matching.py
      - pipeline/policies/dexvla/language.py
      - pipeline/policies/dexvla/modeling_dexvla.py
      - pipeline/policies/dexvla/processor_dexvla.py
      - pipeline/policies/dexvla/tactile_routing.py
      - pipeline/policies/dexvla/token_cache.py
      - pipeline/policies/dexvla/transformer.py
      - pipeline/policies/dexvla/vision.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_features.py
      - pipeline/reports/__init__.py
      - pipeline/reports/collection.py
      - pipeline/reports/sa_demos.py
      - pipeline/reports/success.py
      - pipeline/reports/teleop_demo.py
      - pipeline/rollout/__init__.py
      - pipeline/rollout/attempts.py
      - pipeline/rollout/collect.py
      - pipeline/rollout/hand_demo.py
      - pipeline/rollout/pick_place.py
      - pipeline/rollout/replay.py
      - pipeline/rollout/sa_demos.py
      - pipeline/rollout/teleop_demo.py
      - pipeline/seeding.py
      - pipeline/sessionlog/__init__.py
      - pipeline/sessionlog/format.py
      - pipeline/sessionlog/reader.py
      - pipeline/sessionlog/recorder.py
      - pipeline/sessionlog/schemas.py
      - pipeline/sessionlog/video.py
      - pipeline/sim/__init__.py
      - pipeline/sim/arm.py
      - pipeline/sim/cameras.py
      - pipeline/sim/contacts.py
      - pipeline/sim/env.py
      - pipeline/sim/hand.py
      - pipeline/sim/hands
      - pipeline/sim/health.py
      - pipeline/sim/kinematics.py
      - pipeline/sim/object_geometry.py
      - pipeline/sim/object_kinds.py
      - pipeline/sim/objects.py
      - pipeline/sim/observation.py
      - pipeline/sim/physics.py
      - pipeline/sim/scenes.py
      - pipeline/sim/success.py
      - pipeline/sim/tactile.py
      - pipeline/sim/ur3e_constants.py
      - pipeline/sim/world.py
      - pipeline/teleop/__init__.py
      - pipeline/teleop/arm_slot.py
      - pipeline/teleop/copilot.py
      - pipeline/teleop/mapping.py
      - pipeline/teleop/messages.py
      - pipeline/teleop/noise.py
      - pipeline/teleop/session.py
      - stages/__init__.py
      - stages/_common.py
      - stages/sa_demos.py
      - models/hand_vla/force_spatial/pretrained_model
      - data/objects/catalog.parquet
    params:
      - seed
      - sim
      - hand_demos
      - teleop
      - teleop_demo.operator_reaction_delay_s
      - teleop_demo.operator_mean_speed_m_s
      - teleop_demo.operator_overshoot
      - teleop_demo.operator_position_error_m
      - teleop_demo.operator_misjudge_prob
      - teleop_demo.operator_misjudge_m
      - teleop_demo.operator_tremor_m
      - teleop_demo.operator_tremor_hz
      - teleop_demo.log_epoch
      - sa_demos
      - operator_model
      - pi_uni.action_space
    outs:
      - data/sa_demos
      - reports/sa_demos/report.json:
          cache: false
    metrics:
      - reports/sa_demos/metrics.json:
          cache: false

  pi_uni_data:
    cmd: python -m stages.pi_uni_data
    deps:
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/control/__init__.py
      - pipeline/control/action_space.py
      - pipeline/control/ik.py
      - pipeline/control/trajectory.py
      - pipeline/data/__init__.py
      - pipeline/data/derive.py
      - pipeline/data/episodes.py
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/read.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/arm_hand_data.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/state_policy.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_features.py
      - pipeline/policies/training.py
      - pipeline/seeding.py
      - pipeline/sim/__init__.py
      - pipeline/sim/arm.py
      - pipeline/sim/hand.py
      - pipeline/sim/hands
      - pipeline/sim/object_geometry.py
      - pipeline/sim/object_kinds.py
      - pipeline/sim/objects.py
      - pipeline/sim/physics.py
      - pipeline/sim/ur3e_constants.py
      - pipeline/sim/world.py
      - stages/__init__.py
      - stages/_common.py
      - stages/pi_uni_data.py
      - data/sa_demos/shared_autonomy
      - models/tactile_ae/encoder.pt
    params:
      - sim.hand
      - pi_uni.action_space
    outs:
      - data/pi_uni_data
      - reports/pi_uni_data/report.json:
          cache: false
    metrics:
      - reports/pi_uni_data/metrics.json:
          cache: false

  pi_uni_privileged:
    cmd: python -m stages.pi_uni_privileged
    deps:
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/codegraph.py
      - pipeline/config.py
      - pipeline/control
      - pipeline/data/__init__.py
      - pipeline/data/derive.py
      - pipeline/data/episodes.py
      - pipeline/data/hf_features.py
      - pipeline/data/lerobot_stats.py
      - pipeline/data/lerobot_writer.py
      - pipeline/data/publish.py
      - pipeline/data/read.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/eval/__init__.py
      - pipeline/eval/pi_uni.py
      - pipeline/eval/stats.py
      - pipeline/guard.py
      - pipeline/operators
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/arm_hand_data.py
      - pipeline/policies/dexvla/__init__.py
      - pipeline/policies/dexvla/configuration_dexvla.py
      - pipeline/policies/dexvla/enhancement.py
      - pipeline/policies/dexvla/features.py
      - pipeline/policies/dexvla/flow_matching.py
      - pipeline/policies/dexvla/language.py
      - pipeline/policies/dexvla/modeling_dexvla.py
      - pipeline/policies/dexvla/processor_dexvla.py
      - pipeline/policies/dexvla/tactile_routing.py
      - pipeline/policies/dexvla/token_cache.py
      - pipeline/policies/dexvla/transformer.py
      - pipeline/policies/dexvla/vision.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/state_policy.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_features.py
      - pipeline/policies/training.py
      - pipeline/rollout/__init__.py
      - pipeline/rollout/arm_hand_policy.py
      - pipeline/rollout/collect.py
      - pipeline/rollout/hand_demo.py
      - pipeline/rollout/pick_place.py
      - pipeline/seeding.py
      - pipeline/sessionlog/__init__.py
      - pipeline/sessionlog/format.py
      - pipeline/sessionlog/recorder.py
      - pipeline/sessionlog/schemas.py
      - pipeline/sessionlog/video.py
      - pipeline/sim/__init__.py
      - pipeline/sim/arm.py
      - pipeline/sim/cameras.py
      - pipeline/sim/contacts.py
      - pipeline/sim/env.py
      - pipeline/sim/hand.py
      - pipeline/sim/hands
      - pipeline/sim/health.py
      - pipeline/sim/kinematics.py
      - pipeline/sim/object_geometry.py
      - pipeline/sim/object_kinds.py
      - pipeline/sim/objects.py
      - pipeline/sim/observation.py
      - pipeline/sim/physics.py
      - pipeline/sim/scenes.py
      - pipeline/sim/success.py
      - pipeline/sim/tactile.py
      - pipeline/sim/ur3e_constants.py
      - pipeline/sim/world.py
      - pipeline/teleop/__init__.py
      - pipeline/teleop/arm_slot.py
      - pipeline/teleop/copilot.py
      - pipeline/teleop/mapping.py
      - pipeline/teleop/messages.py
      - pipeline/teleop/noise.py
      - pipeline/teleop/session.py
      - stages/__init__.py
      - stages/_common.py
      - stages/pi_uni_privileged.py
      - data/sa_demos/shared_autonomy
      - data/objects/catalog.parquet
    params:
      - seed
      - sim
      - pi_uni.action_space
      - pi_uni_privileged
    outs:
      - models/pi_uni_privileged
      - reports/pi_uni_privileged/report.json:
          cache: false
    metrics:
      - reports/pi_uni_privileged/metrics.json:
          cache: false

  pi_uni:
    foreach: ${pi_uni.variants}
    do:
      cmd: python -m stages.pi_uni ${item}
      deps:
        - pipeline/__init__.py
        - pipeline/artifacts.py
        - pipeline/codegraph.py
        - pipeline/config.py
        - pipeline/control
        - pipeline/data/__init__.py
        - pipeline/data/derive.py
        - pipeline/data/episodes.py
        - pipeline/data/hf_features.py
        - pipeline/data/lerobot_stats.py
        - pipeline/data/lerobot_writer.py
        - pipeline/data/publish.py
        - pipeline/data/read.py
        - pipeline/data/recording.py
        - pipeline/data/schema.py
        - pipeline/data/validate.py
        - pipeline/errors.py
        - pipeline/eval/__init__.py
        - pipeline/eval/pi_uni.py
        - pipeline/eval/stats.py
        - pipeline/guard.py
        - pipeline/operators
        - pipeline/parallel
        - pipeline/params.py
        - pipeline/paths.py
        - pipeline/policies/__init__.py
        - pipeline/policies/dexvla/__init__.py
        - pipeline/policies/dexvla/action_chunks.py
        - pipeline/policies/dexvla/configuration_dexvla.py
        - pipeline/policies/dexvla/enhancement.py
        - pipeline/policies/dexvla/features.py
        - pipeline/policies/dexvla/finetune.py
        - pipeline/policies/dexvla/flow_matching.py
        - pipeline/policies/dexvla/language.py
        - pipeline/policies/dexvla/modeling_dexvla.py
        - pipeline/policies/dexvla/processor_dexvla.py
        - pipeline/policies/dexvla/tactile_routing.py
        - pipeline/policies/dexvla/token_cache.py
        - pipeline/policies/dexvla/transformer.py
        - pipeline/policies/dexvla/vision.py
        - pipeline/policies/frame_cache.py
        - pipeline/policies/hand_data.py
        - pipeline/policies/lerobot_slot.py
        - pipeline/policies/lstm_hand.py
        - pipeline/policies/pi_uni.py
        - pipeline/policies/pi_uni_train.py
        - pipeline/policies/pretrain.py
        - pipeline/policies/state_policy.py
        - pipeline/policies/tactile_ae.py
        - pipeline/policies/tactile_dataset.py
        - pipeline/policies/tactile_features.py
        - pipeline/policies/train.py
        - pipeline/policies/training.py
        - pipeline/rollout/__init__.py
        - pipeline/rollout/arm_hand_policy.py
        - pipeline/rollout/collect.py
        - pipeline/rollout/hand_demo.py
        - pipeline/rollout/pick_place.py
        - pipeline/seeding.py
        - pipeline/sessionlog/__init__.py
        - pipeline/sessionlog/format.py
        - pipeline/sessionlog/recorder.py
        - pipeline/sessionlog/schemas.py
        - pipeline/sessionlog/video.py
        - pipeline/sim/__init__.py
        - pipeline/sim/arm.py
        - pipeline/sim/cameras.py
        - pipeline/sim/contacts.py
        - pipeline/sim/env.py
        - pipeline/sim/hand.py
        - pipeline/sim/hands
        - pipeline/sim/health.py
        - pipeline/sim/kinematics.py
        - pipeline/sim/object_geometry.py
        - pipeline/sim/object_kinds.py
        - pipeline/sim/objects.py
        - pipeline/sim/observation.py
        - pipeline/sim/physics.py
        - pipeline/sim/scenes.py
        - pipeline/sim/success.py
        - pipeline/sim/tactile.py
        - pipeline/sim/ur3e_constants.py
        - pipeline/sim/world.py
        - pipeline/teleop/__init__.py
        - pipeline/teleop/arm_slot.py
        - pipeline/teleop/copilot.py
        - pipeline/teleop/mapping.py
        - pipeline/teleop/messages.py
        - pipeline/teleop/noise.py
        - pipeline/teleop/session.py
        - stages/__init__.py
        - stages/_common.py
        - stages/pi_uni.py
        - data/pi_uni_data
        - models/base_model/pretrained_model
        - data/objects/catalog.parquet
      params:
        - seed
        - sim
        - pi_uni
      outs:
        - models/pi_uni/${item}
        - reports/pi_uni/train/${item}/report.json:
            cache: false
      metrics:
        - reports/pi_uni/train/${item}/metrics.json:
            cache: false
      plots:
        - reports/pi_uni/train/${item}/curve.csv:
            cache: false

  pi_uni_eval:
    cmd: python -m stages.pi_uni_eval
    deps:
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
      - pipeline/data/mcap_convert.py
      - pipeline/data/publish.py
      - pipeline/data/recording.py
      - pipeline/data/schema.py
      - pipeline/data/validate.py
      - pipeline/errors.py
      - pipeline/eval/__init__.py
      - pipeline/eval/pi_uni.py
      - pipeline/eval/stats.py
      - pipeline/guard.py
      - pipeline/operators
      - pipeline/parallel
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/policies/__init__.py
      - pipeline/policies/dexvla/__init__.py
      - pipeline/policies/dexvla/configuration_dexvla.py
      - pipeline/policies/dexvla/enhancement.py
      - pipeline/policies/dexvla/features.py
      - pipeline/policies/dexvla/flow_matching.py
      - pipeline/policies/dexvla/language.py
      - pipeline/policies/dexvla/modeling_dexvla.py
      - pipeline/policies/dexvla/processor_dexvla.py
      - pipeline/policies/dexvla/tactile_routing.py
      - pipeline/policies/dexvla/token_cache.py
      - pipeline/policies/dexvla/transformer.py
      - pipeline/policies/dexvla/vision.py
      - pipeline/policies/hand_data.py
      - pipeline/policies/lerobot_slot.py
      - pipeline/policies/lstm_hand.py
      - pipeline/policies/state_policy.py
      - pipeline/policies/tactile_ae.py
      - pipeline/policies/tactile_features.py
      - pipeline/policies/training.py
      - pipeline/reports/__init__.py
      - pipeline/reports/pi_uni.py
      - pipeline/reports/success.py
      - pipeline/rollout/__init__.py
      - pipeline/rollout/arm_hand_policy.py
      - pipeline/rollout/attempts.py
      - pipeline/rollout/collect.py
      - pipeline/rollout/hand_demo.py
      - pipeline/rollout/pick_place.py
      - pipeline/rollout/replay.py
      - pipeline/rollout/sa_demos.py
      - pipeline/rollout/teleop_demo.py
      - pipeline/seeding.py
      - pipeline/sessionlog/__init__.py
      - pipeline/sessionlog/format.py
      - pipeline/sessionlog/reader.py
      - pipeline/sessionlog/recorder.py
      - pipeline/sessionlog/schemas.py
      - pipeline/sessionlog/video.py
      - pipeline/sim/__init__.py
      - pipeline/sim/arm.py
      - pipeline/sim/cameras.py
      - pipeline/sim/contacts.py
      - pipeline/sim/env.py
      - pipeline/sim/hand.py
      - pipeline/sim/hands
      - pipeline/sim/health.py
      - pipeline/sim/kinematics.py
      - pipeline/sim/object_geometry.py
      - pipeline/sim/object_kinds.py
      - pipeline/sim/objects.py
      - pipeline/sim/observation.py
      - pipeline/sim/physics.py
      - pipeline/sim/scenes.py
      - pipeline/sim/success.py
      - pipeline/sim/tactile.py
      - pipeline/sim/ur3e_constants.py
      - pipeline/sim/world.py
      - pipeline/teleop/__init__.py
      - pipeline/teleop/arm_slot.py
      - pipeline/teleop/copilot.py
      - pipeline/teleop/mapping.py
      - pipeline/teleop/messages.py
      - pipeline/teleop/noise.py
      - pipeline/teleop/session.py
      - stages/__init__.py
      - stages/_common.py
      - stages/pi_uni_eval.py
      - models/pi_uni
      - models/pi_uni_privileged
      - models/hand_vla/force_spatial/pretrained_model
      - reports/sa_demos/report.json
      - data/objects/catalog.parquet
    params:
      - seed
      - sim
      - teleop
      - sa_demos.copilot
      - sa_demos.copilot_variant
      - pi_uni.variants
      - pi_uni.action_space
      - pi_uni_eval
    outs:
      - reports/pi_uni/report.json:
          cache: false
      - reports/pi_uni/success.png:
          cache: false
    metrics:
      - reports/pi_uni/metrics.json:
          cache: false

  bench_dag:
    cmd: python -m benchmarks.dag
    deps:
      - reports/hand_vla/report.json
      - reports/crosssim_eval/report.json
      - reports/hand_vla/train/force/report.json
      - reports/hand_vla/train/force_spatial/report.json
      - reports/hand_vla/train/force_spatial_full/report.json
      - reports/hand_vla/train/force_spatial_scratch/report.json
      - reports/hand_vla/train/none/report.json
      - reports/base_data/report.json
      - reports/base_model/report.json
      - reports/sa_demos/report.json
      - reports/pi_uni_data/report.json
      - reports/pi_uni_privileged/report.json
      - reports/pi_uni/train/uni_origin/report.json
      - reports/pi_uni/train/uni_enhance/report.json
      - reports/pi_uni/report.json
      - reports/objects/report.json
      - reports/grasp_check/report.json
      - reports/hand_demos/report.json
      - reports/tactile_ae/report.json
      - reports/lstm_hand/report.json
      - reports/lstm_hand_eval/report.json
      - reports/hand_vla_demos/report.json
      - reports/hand_vla_features/report.json
      - reports/teleop_demo/report.json
      - benchmarks/__init__.py
      - benchmarks/dag.py
      - benchmarks/probe.py
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/dvcfile.py
      - pipeline/errors.py
      - pipeline/eval/__init__.py
      - pipeline/eval/stats.py
      - pipeline/paths.py
      - pipeline/reports/__init__.py
      - pipeline/reports/paper.py
      - pipeline/reports/success.py
      - pipeline/reports/summary.py
    outs:
      - reports/bench/dag.json:
          cache: false
    metrics:
      - reports/bench/dag.metrics.json:
          cache: false

  report:
    cmd: python -m stages.report
    deps:
      - reports/sa_demos/report.json
      - reports/pi_uni/report.json
      - reports/hand_vla/report.json
      - reports/grasp_check/report.json
      - reports/lstm_hand_eval/report.json
      - reports/teleop_demo/report.json
      - reports/bench/dag.json
      - pipeline/__init__.py
      - pipeline/artifacts.py
      - pipeline/config.py
      - pipeline/errors.py
      - pipeline/eval/__init__.py
      - pipeline/eval/stats.py
      - pipeline/parallel/__init__.py
      - pipeline/parallel/dask.py
      - pipeline/params.py
      - pipeline/paths.py
      - pipeline/reports/__init__.py
      - pipeline/reports/paper.py
      - pipeline/reports/success.py
      - pipeline/reports/summary.py
      - stages/__init__.py
      - stages/_common.py
      - stages/report.py
    outs:
      - reports/summary.json:
          cache: false
      - reports/summary.md:
          cache: false
    metrics:
      - reports/summary.metrics.json:
          cache: false
    plots:
      - reports/summary.png:
          cache: false
      - reports/summary_rows.csv:
          cache: false

# How the curves are drawn by `dvc plots show` / `dvc plots diff`.
plots:
  - reports/tactile_ae/curve.csv:
      x: step
      y: [train_loss, val_loss]
  - reports/lstm_hand/curve.csv:
      x: step
      y: [train_loss, val_loss]
  - reports/summary_rows.csv:
      template: bar_horizontal
      x: ours
      y: row
      title: "ours per summary row (percent; collection rates: trajectories/hour, modelled)"
