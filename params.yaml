# dexcopilot default profile: the paper's sizes where a stage has one. Every key is required;
# pipeline/config.py documents each section and rejects unknown keys and wrong types.
seed: 0

sim:
  control_hz: 30.0      # control and recording rate (the paper's 30 Hz)
  substeps: 16          # physics steps per tick (timestep 1/480 s)
  image_height: 96
  image_width: 128
  cameras: [scene_left, scene_right, wrist]
  render: false         # stages that record images switch this on
  tactile: true
  shadows: false
  hand: xhand           # xhand (12 DoF) | coupled6 (6 actuated DoF, coupled joints)

objects:
  n_hand_train: 60
  n_arm_train: 20
  n_unseen: 30
  size_range_m: [0.03, 0.12]
  mass_range_kg: [0.02, 0.5]
  friction_range: [0.4, 1.2]

grasp_check:
  lift_m: 0.10
  hold_s: 2.0
  close_s: 1.0
  held_min_lift_m: 0.08
  max_objects: 0        # 0 = the whole catalog
  workers: 0            # 0 = one per core

hand_demos:
  n_controller: 68        # the paper's 68 parameterised force-adaptive demos
  n_teleop: 150           # the paper's 150 human hand-teleop demos (simulated operator)
  split: hand_train
  workers: 0              # 0 = one per core
  # force-adaptive controller q_c(i) = q_m(i) + q0 exp(-k f_z(i)), sampled per demo
  controller_q0: [0.6, 1.1]             # rad
  controller_k: [0.02, 0.08]            # 1/N
  controller_finger_scale: [0.85, 1.15]
  controller_thumb_lag_s: [0.0, 0.3]
  # simulated hand teleoperation (retargeted human hand, no tactile feedback)
  teleop_reaction_delay_s: [0.1, 0.4]
  teleop_close_s: [0.4, 1.0]
  teleop_closure: [0.55, 1.0]           # fraction of the open -> closed synergy
  teleop_finger_variation: [-0.15, 0.1]
  teleop_thumb_lag_s: [0.0, 0.25]
  teleop_tracking_noise_rad: [0.005, 0.03]
  teleop_tremor_rad: [0.0, 0.03]
  teleop_tremor_hz: [4.0, 10.0]
  # simulated handheld operator (moves the hand: approach, wait, lift, hold)
  operator_approach_s: [0.8, 1.6]
  operator_approach_tilt_deg: [0.0, 45.0]
  operator_grasp_wait_s: [0.8, 1.5]
  operator_reaction_delay_s: [0.15, 0.4]
  operator_position_error_m: [-0.006, 0.006]
  operator_tremor_m: [0.0005, 0.002]
  operator_tremor_hz: [6.0, 11.0]

tactile_ae:               # convolutional autoencoder, one fingertip (3, 10, 12) -> 128 latent
  model:
    latent_dim: 128
    channels: [16, 32]
  train:
    steps: 1000
    batch_size: 256
    lr: 0.002
    warmup_steps: 50
    final_lr_fraction: 0.05
    weight_decay: 0.0001
    empty_fraction: 0.1       # share of each batch that is no-contact maps
    contact_threshold_n: 0.0001
    val_fraction: 0.1         # held-out episodes
    eval_every: 100
    max_eval_maps: 2048
    torch_threads: 1

lstm_hand:                # vision-free LSTM over x_t = [q (12), tau (12), forces (15)]
  episodes: successful    # imitate successful demos only (failed ones stay in the dataset, labelled)
  model:
    window: 10
    hidden_size: 128
    num_layers: 1
    head_hidden: 128
    dropout: 0.0
  train:
    epochs: 20
    batch_size: 256
    lr: 0.002
    warmup_steps: 50
    final_lr_fraction: 0.05
    weight_decay: 0.0001
    grad_clip_norm: 1.0
    val_fraction: 0.1
    torch_threads: 1

lstm_hand_eval:
  trials_per_split: 50
  splits: [hand_train, unseen]
  workers: 0

hand_vla_demos:           # the LSTM expert grasps in handheld clutter, approach included (wrist camera, language, tactile)
  split: hand_train
  n_objects: 0              # 0 = every object of the split (the paper's 60); else a seeded choice of that many
  successes_per_object: 3   # the paper's 180 successful trajectories over 60 objects
  max_attempts_per_object: 10  # an object that misses its successes by then is reported, not retried
  clutter_objects: [3, 6]   # objects per scene, target included, from the same split
  episodes: successful      # the dataset holds the successful attempts (all: every attempt, labelled)
  workers: 0                # 0 = one per core
  # the simulated handheld operator samples hand_demos' operator_* ranges

base_data:                # the base model's pretraining corpus: scripted experts, both hands, both modes (docs/policy.md)
  hands: [xhand, coupled6]
  handheld_episodes: [200, 100]  # per hand: the handheld operator + force-adaptive controller, approach recorded (wrist camera)
  arm_episodes: [100, 0]         # per hand: the VR operator + force-adaptive copilot, pick-and-place (three cameras);
                                 # none with coupled6: its copilot placed 0 of 8 sessions (docs/policy.md)
  procedural_objects: 40    # plain shapes outside the catalog, beside hand_train (never arm_train or unseen)
  procedural_fraction: 0.3  # of targets
  clutter_fraction: 0.5     # of scenes with other objects (handheld: clutter_objects in all; arm: 2-4)
  clutter_objects: [3, 6]
  placements: [default, corner, orientation]  # arm episodes cycle through them
  arm_max_time_s: 30.0
  episodes: successful      # the datasets hold the successful episodes (all: every one, labelled)
  workers: 0

base_model:               # DexVLA pretrained on every base_data embodiment: the pi0 stand-in every SFT starts from
  steps: 3000             # batch 32: about 1.4 passes over the corpus's training frames
  batch_size: 32
  lr: 3.0e-4
  val_fraction: 0.1       # episodes held out per embodiment
  eval_every: 250
  train_autocast: auto    # bf16 where the CPU has bf16 units
  torch_threads: 2

hand_vla:                 # DexGrasp-VLA: one model per variant (dvc foreach), same data, seed, steps, selection rule
  variants: [none, force, force_spatial, force_spatial_scratch, force_spatial_full]  # no tactile (pi_hand-origin), z^tac-f, z^tac-f + z^tac-s; _scratch: from random weights; _full: full fine-tuning from base
  init: base                # base (SFT from models/base_model) | scratch
  steps: 2000               # optimiser steps, batch 32: about 2.4 passes over the demos (27k training frames)
  batch_size: 32
  lr: 3.0e-4
  val_episodes: 17          # held-out episodes (10 %); the best validation loss is kept
  eval_every: 100           # steps between validations
  freeze_vision: true       # the SFT path: the base's camera encoder frozen, its image tokens cached (init base only)
  dropout: 0.0              # in attention, MLPs and residuals (DexVLA's default 0.05 costs a third of a step and bought nothing: reports/bench/dropout.json)
  torch_threads: 2

hand_vla_eval:            # the evaluation plan of DexGrasp-VLA (docs/hand_vla_eval.md), fixed before any result
  clutter_trials: [[hand_train, 120], [unseen, 90]]   # paired trials per policy: 2 per hand_train object, 3 per unseen
  clutter_objects: [3, 6]  # objects per clutter scene, target included
  occlusion_split: hand_train
  occlusion_trials: 180    # 3 per hand_train object
  visible_s: 3.0           # from the pre-grasp, images visible: the policy grasps
  occluded_s: 10.0         # then every image the policy reads is black
  lift_m: 0.10             # during the blackout the operator lifts,
  lift_s: 1.0
  carry_m: 0.15            # carries sideways,
  carry_s: 2.0
  reorient_deg: 45.0       # rolls the hand about the fingers' axis,
  reorient_s: 1.5
  shake_m: 0.015           # shakes it (sinusoid, amplitude and frequency),
  shake_hz: 3.0
  shake_s: 2.0
  load_fraction: 0.5       # and a downward pull of 0.5 x the object's weight acts on it
  load_start_s: 9.5        # from 9.5 s to the end (13 s)
  workers: 0

crosssim_eval:            # hand policies in MuJoCo and its PyBullet twin on hand_vla_eval's first clutter trials (docs/crosssim.md)
  clutter_trials: [[hand_train, 60], [unseen, 30]]   # one per object: the plan's targets cycle over each split
  policies: [force_adaptive, lstm, vla_none, vla_force, vla_force_spatial]  # VLAs also run on Bullet physics + MuJoCo images
  bootstrap: 2000          # resamples of the objects for the transfer ratio's interval
  mujoco_rerun: 3          # MuJoCo runs per policy made here; the rest are hand_vla_eval's rows, which these must reproduce
  workers: 0

pi_uni:                   # the end-to-end arm-hand VLA: one model per variant (dvc foreach), SFT from the base on data/pi_uni_data
  variants: [uni_origin, uni_enhance]   # named configs in pipeline/policies/pi_uni.py (origin: no enhancement)
  action_space: ee_delta    # joint_abs | joint_delta | ee_delta (hand-target increments through the teleop IK; docs/pi_uni.md)
  enhancement_lambda: 0.2   # L_main + lambda (L_hand + L_arm)
  steps: 3000
  batch_size: 32
  lr: 3.0e-4
  dropout: 0.0
  val_episodes: 10          # the curve's validation loss only: checkpoints are chosen by rollouts
  eval_every: 250
  select_from: 1500         # checkpoints from this step on are scored in closed loop
  select_trials: 20         # trials per checkpoint, arm_train objects, seeds of their own
  select_max_time_s: 30.0
  freeze_vision: true
  vision_keypoints: 0       # K > 0: a spatial-softmax keypoint token per camera (where, not only what; needs freeze_vision: false)
  workers: 0
  torch_threads: 2

pi_uni_privileged:        # the privileged-state reference: relative, current simulator state -> action chunks (no camera)
  action_spaces: [joint_abs, joint_delta, ee_delta]   # one model each: the report's action-space comparison
  hidden: 512
  layers: 3
  chunk: 16
  n_action_steps: 8
  steps: 3000
  batch_size: 256
  lr: 1.0e-3
  check_trials: 40          # closed-loop trials per action space (arm_train, seeds of their own)
  max_time_s: 30.0
  workers: 0
  torch_threads: 2

pi_uni_eval:              # the evaluation plan of pi_uni (docs/pi_uni.md), fixed before any result
  trials: [[arm_train, 80], [unseen, 120]]            # 200 paired trials per policy: 4 per object, seen and unseen
  occlusion_trials: [[arm_train, 40], [unseen, 60]]   # the camera-occlusion protocol, pi_uni variants only
  occlusion_cameras: [scene_left, scene_right]        # black from the grasp's start to the end; the wrist camera stays
  occlusion_delay_s: 0.0
  max_time_s: 30.0
  workers: 0

teleop:                   # the teleop stack: relative motion mapping limits and the live endpoint
  workspace_lo: [-0.20, -0.30, 0.02]   # m, world box the hand target is clamped to
  workspace_hi: [0.30, 0.30, 0.45]
  max_speed_m_s: 0.5                   # end-effector speed limits on the mapped target
  max_angular_speed_rad_s: 2.0
  stale_s: 0.1                         # watchdog: a live stream older than this holds the arm
  port: 9870                           # UDP port of `python -m pipeline.teleop.live`

teleop_demo:              # simulated VR operator picks and places every arm_train object
  split: arm_train
  max_objects: 0          # 0 = every object of the split
  repeats: 3              # sessions per object and variant
  variants: [shared, full]  # shared autonomy (force-adaptive copilot) | full teleoperation
  max_time_s: 30.0
  render: false           # no cameras: the force-adaptive copilot's reference collection rate (pi_uni learns from sa_demos)
  workers: 0
  session_hours: 1.0     # modelled collection session for trajectories/hour/person
  operator_reaction_delay_s: [0.2, 0.45]
  operator_mean_speed_m_s: [0.12, 0.25]
  operator_overshoot: [0.0, 0.1]          # fraction of a long reach overshot, then corrected
  operator_position_error_m: [-0.008, 0.008]  # misjudged pre-grasp, per horizontal axis
  operator_misjudge_prob: 0.15            # chance of a large misjudgement of the first pre-grasp
  operator_misjudge_m: [0.02, 0.04]
  operator_tremor_m: [0.0005, 0.002]
  operator_tremor_hz: [6.0, 11.0]
  log_epoch: "2025-11-01T00:00:00Z"  # session time 0 in the MCAP logs (ISO 8601 UTC): Foxglove opens them at this date, reruns give identical files

sa_demos:                 # shared autonomy as the paper ran it: the VR operator drives the arm, DexGrasp-VLA the hand; full teleop beside it
  split: arm_train
  max_objects: 0            # 0 = every object of the split
  successes_per_object: 5   # the paper's 100 shared-autonomy demonstrations over 20 objects (and 100 full-teleop ones)
  max_attempts_per_object: 12
  variants: [shared, full]
  copilot: lerobot          # lerobot: DexGrasp-VLA decides its grasps (wrist camera, touch) | force_adaptive: privileged trigger
  copilot_variant: force_spatial
  max_time_s: 30.0
  noise_position_m: [0.0, 0.01]   # DART noise on the executed arm target, per attempt (std, horizontal)
  noise_vertical_m: [0.0, 0.003]
  noise_yaw_rad: [0.0, 0.02]
  balance_sides: true       # attempts alternate the target region's side per object
  round_grasp_along_reach: true   # round objects: fingers along the reach, not an invisible body axis
  replay_gate: 0.95         # kept sessions replayed open loop must place again (joint_abs and pi_uni's action space)
  workers: 0
  session_hours: 1.0

operator_model:           # operator time and workload model (docs/operator_model.md); simulated, not people
  reset_s: 12.0
  retry_overhead_s: 6.0
  max_attempts: 3
  fatigue_per_hour_per_dof: 0.005

parallel:                 # where collection and evaluation episodes run (docs/scale_out.md)
  backend: local          # local (worker processes here) | dask
  address: ""             # dask: "" = a LocalCluster on this machine, or tcp://host:8786 (an existing cluster)

bench:
  ticks: 150           # per timing block (5 s of holding at 30 Hz)
  repeats: 5            # blocks, each after a fresh grasp; the JSON reports medians
  parallel_episodes: 64 # hand-demo episodes per backend and worker count (bench_parallel)
  parallel_tasks: 200   # no-op tasks for the per-task overhead
  parallel_rounds: 3    # bench_parallel: alternating rounds of 1 worker, 2 workers, Dask (median ratios)
  session_logs: 6       # teleop_demo sessions recorded in every log format (bench_session_logs)
  policy_iters: 200     # bench_policy: chunk inferences timed per path
  policy_e2e_steps: 16  # bench_policy: optimiser steps of each end-to-end training run
  policy_rounds: 3      # bench_policy: rounds of the alternating end-to-end runs (median reported)
