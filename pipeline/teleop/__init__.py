"""The shared-autonomy teleoperation stack a real VR device plugs into through the same interfaces as
the simulated operators (pipeline/operators).

- messages.py   VRSample / Buttons / OperatorView and the `OperatorInput` protocol (every input)
- mapping.py    relative motion mapping T_robot,t = T_robot,0 (T_VR,0^-1 T_VR,t), clutch, limits
- arm_slot.py   the arm slot: the operator (mapping + IK), a policy, or a policy with operator takeover
- copilot.py    the hand slot: any HandPolicy as the shared-autonomy copilot, or the operator's hand tracking
- session.py    the teleop loop (90 Hz input + IK, 30 Hz hand + recording)
- endpoint.py   live UDP pose endpoint with validation counters and a watchdog
- live.py       the live / replay command line (`python -m pipeline.teleop.live`); client.py sends
Session logs (MCAP) are pipeline/sessionlog.
"""
