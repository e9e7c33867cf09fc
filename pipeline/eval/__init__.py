"""Evaluation: protocols as functions of the env, and the statistics every report uses."""
