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
teleop_demo:
  repeats: 1
  max_objects: 2
bench:
  ticks: 60
  repeats: 2
  parallel_episodes: 4
  parallel_tasks: 20
  session_logs: 2
