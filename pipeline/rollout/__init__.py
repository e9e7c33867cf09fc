"""Rollouts: run an operator/controller combination in the env and record the frames."""
