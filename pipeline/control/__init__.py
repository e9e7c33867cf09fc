"""Control: the arm's QP inverse kinematics, the force-adaptive grasp controller, the scripted grasp
planner, trajectory helpers, and the two policy slots (`slots.py`: HandPolicy and ArmPolicy with
their name -> factory registries).
"""
