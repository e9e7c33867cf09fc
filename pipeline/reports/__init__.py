"""Reports: the tables, metrics and figures stages write (success with Wilson intervals, per-object tables).

- success.py      success rates, per-object tables and bar charts shared by every report
- hand_grasp.py   the handheld grasp evaluation (lstm_hand_eval)
- teleop_demo.py  shared autonomy against full teleoperation, with the operator-time model
"""
