"""Control: inverse kinematics for the arm (and, later, relative motion mapping and the hand controllers)."""
