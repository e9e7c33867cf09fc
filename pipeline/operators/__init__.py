"""Simulated people: stand-ins for the human operator, each a model with its parameters sampled from the seed.

- vr_operator.py        a person with a VR controller doing a pick-and-place (shared autonomy or full teleop)
- handheld_operator.py  a person holding the hand: approach, wait for the grasp, lift, hold
- hand_teleop.py        retargeted hand tracking of the fingers, no tactile feedback (a HandPolicy)
- tremor.py             physiological tremor shared by the operators
- workload.py           operator time and workload model (trajectories/hour/person; docs/operator_model.md)

Every figure that depends on these models says so: they are models, not people.
"""
