"""Rollouts: run any arm slot x hand slot combination in the env, record the frames, in parallel workers.

- hand_demo.py    one handheld grasp (simulated operator + a hand policy); the hand_demos collection
- pick_place.py   one teleoperated pick-and-place in arm mode (arm slot x hand slot, MCAP-logged)
- teleop_demo.py  the teleop_demo collection: both variants, published with their logs
- grasp_check.py  the scripted lift-and-hold of every catalog object (handheld, or arm mode through IK)
- collect.py      resumable, parallel collection into an EpisodeStore
"""
