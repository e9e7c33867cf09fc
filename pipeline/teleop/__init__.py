"""Simulated operators (handheld, hand teleoperation) that stand in for the human, behind the same
interfaces a real input device would use."""
