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

bench:
  ticks: 150           # per timing block (5 s of holding at 30 Hz)
  repeats: 5            # blocks, each after a fresh grasp; the JSON reports medians
