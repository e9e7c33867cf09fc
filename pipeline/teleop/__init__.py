"""The operator side: simulated operators that stand in for the human, and the shared-autonomy
teleoperation stack a real VR device plugs into through the same interfaces.

- messages.py      VRSample / Buttons / OperatorView and the `OperatorInput` protocol (every input)
- vr_operator.py   simulated VR operator (pick-and-place; shared autonomy or full teleoperation)
- endpoint.py      live UDP pose endpoint with validation counters and a watchdog; client.py sends
- replay.py        a recorded session's VR stream as an input
- mapping.py       relative motion mapping T_robot,t = T_robot,0 (T_VR,0^-1 T_VR,t), clutch, limits
- copilot.py       the hand slot: any hand controller as the shared-autonomy copilot
- session.py       the teleop loop (90 Hz input + IK, 30 Hz hand + recording); live.py its CLI
- recorder.py      MCAP session logs (log_format.py: topics, Foxglove/dexcopilot schemas, codecs);
                   pipeline/data/mcap_convert.py reads them
- workload.py      operator time and workload model (trajectories/hour/person)
- handheld_operator.py, hand_teleop.py, motion.py   the handheld grasp operator and shared motion models
"""
