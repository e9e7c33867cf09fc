"""Policies and their training.

- hand_data.py, tactile_ae*.py, lstm_hand*.py: the hand copilot's bootstrap models (tactile autoencoder
  f^{tac-s}, the vision-free LSTM) on plain arrays, sized from the hand (`HandDims`).
- dexvla/: DexVLA, a compact pi0-style flow-matching VLA with tactile inputs and Arm-Hand Feature
  Enhancement, as a LeRobot policy (type `dexvla`). One class serves as the hand copilot DexGrasp-VLA
  and as the end-to-end arm-hand policy pi_uni; the paper's ablations are configs of it.
- training.py: the one training-loop skeleton the three trainers share.
- train.py: the training entry point for LeRobot policies (seeded, resumable, validated on held-out
  episodes, SFT from a base checkpoint), for DexVLA or any LeRobot policy config.
- frame_cache.py: every camera frame of a dataset decoded once per dataset version into memory-mapped
  arrays, which train.py reads instead of decoding per sample.
- lerobot_slot.py: any LeRobot `PreTrainedPolicy` with its processors in the hand or arm slot.
- tactile_features.py: `TactileLatentStep`, the processor step that owns the tactile autoencoder and
  computes `observation.tactile.latent` the same way (same bits) for datasets and rollouts;
  tactile_dataset.py: a hand dataset plus those latents, as a derived dataset (stage hand_vla_features).
"""
