# Smoke profile: overrides merged onto params.yaml by `python -m pipeline.profiles smoke`
# (tests run the whole DAG with it in a temporary copy of the repo).
grasp_check:
  max_objects: 6
  hold_s: 0.5
hand_demos:
  n_controller: 4
  n_teleop: 6
tactile_ae:
  train:
    steps: 20
    eval_every: 10
lstm_hand:
  episodes: all
  train:
    epochs: 2
lstm_hand_eval:
  trials_per_split: 2
hand_vla_demos:
  n_objects: 2
  successes_per_object: 1
  max_attempts_per_object: 2
  episodes: all             # the smoke LSTM barely grasps: keep its attempts so the dataset is never empty
base_data:
  handheld_episodes: [2, 1]
  arm_episodes: [1, 0]
  procedural_objects: 5
  arm_max_time_s: 20.0
  episodes: all             # a failed scripted episode must not leave an embodiment empty
base_model:
  steps: 4
  eval_every: 2
hand_vla:
  steps: 4
  eval_every: 2
  val_episodes: 1
hand_vla_eval:
  clutter_trials: [[hand_train, 2], [unseen, 1]]
  occlusion_trials: 1
crosssim_eval:
  clutter_trials: [[hand_train, 1], [unseen, 1]]
  policies: [force_adaptive, lstm, vla_force_spatial]
  bootstrap: 200
teleop_demo:
  repeats: 1
  max_objects: 2
bench:
  ticks: 60
  repeats: 2
  parallel_episodes: 4
  parallel_tasks: 20
  parallel_rounds: 1
  session_logs: 2
  policy_iters: 20
  policy_e2e_steps: 2
  policy_rounds: 1
sa_demos:
  copilot: force_adaptive   # the smoke DexGrasp-VLA (4 steps) grasps nothing; tests/rollout/test_sa_demos.py runs the VLA copilot
  max_objects: 2
  successes_per_object: 1
  max_attempts_per_object: 2
pi_uni:
  steps: 4
  eval_every: 2
  select_from: 2
  select_trials: 1
  select_max_time_s: 3.0
  val_episodes: 1
pi_uni_privileged:
  steps: 10
  check_trials: 1
  max_time_s: 3.0
pi_uni_eval:
  trials: [[arm_train, 1], [unseen, 1]]
  occlusion_trials: [[arm_train, 1]]
  max_time_s: 3.0
