"""Teleop latency benchmark -> reports/bench/teleop.json.

1. IK solve time: `ArmIK.solve` at the 90 Hz input period along a pick-and-place-like hand path
   (reach, descend, lift, carry), median and p99 over every solve.
2. Pose-to-command latency on loopback: a real client process streams VR samples at 90 Hz to the
   live UDP endpoint; for each sample, the time from its arrival on the endpoint's socket thread to
   the arm joint command leaving the relative motion mapping and the IK (p50, p99).
Targets (ISSUE 4): IK median < 1 ms; pose-to-command p99 < 5 ms (the paper's whole VR chain < 100 ms).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from datetime import datetime, timezone

import numpy as np

import pipeline  # noqa: F401  (sets MUJOCO_GL before mujoco is first imported)
from benchmarks.probe import machine_probe_us
from pipeline.artifacts import wall_time_s, write_report
from pipeline.control.grasp_planner import palm_down_rotation
from pipeline.control.ik import ArmIK
from pipeline.control.trajectory import minimum_jerk
from pipeline.errors import exit_on_error
from pipeline.params import load_params
from pipeline.paths import BENCH_TELEOP
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.physics import quat_from_matrix
from pipeline.teleop.arm_slot import OperatorArm
from pipeline.teleop.endpoint import UDPPoseEndpoint
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.messages import VR_RATE_HZ

STREAM_S = 6.0


def _percentiles(xs: list[float]) -> dict[str, float]:
    a = np.asarray(xs) * 1e3
    return {"median_ms": round(float(np.median(a)), 4), "p99_ms": round(float(np.percentile(a, 99)), 4), "max_ms": round(float(a.max()), 4), "n": len(xs)}


def _path() -> list[np.ndarray]:
    """Hand targets at 90 Hz: home -> above an object -> down -> up -> over the target region."""
    quat = quat_from_matrix(palm_down_rotation(np.array([1.0, 0.3, 0.0])))
    waypoints = [(0.05, 0.0, 0.22), (0.02, -0.08, 0.17), (0.02, -0.08, 0.09), (0.02, -0.08, 0.19), (0.04, 0.13, 0.19)]
    out = []
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        for k in range(int(1.2 * VR_RATE_HZ)):
            p = np.asarray(a) + (np.asarray(b) - np.asarray(a)) * minimum_jerk((k + 1) / (1.2 * VR_RATE_HZ))
            out.append(np.concatenate([p, quat]))
    return out


def ik_timing(hand: str, repeats: int = 3) -> dict:
    ik = ArmIK(hand, 1.0 / VR_RATE_HZ)
    times: list[float] = []
    for _ in range(repeats):
        q = np.array(UR.HOME_Q)
        for target in _path():
            t0 = time.perf_counter()
            q = ik.solve(q, target)
            times.append(time.perf_counter() - t0)
    return _percentiles(times)


def pose_to_command(hand: str) -> dict:
    ik = ArmIK(hand, 1.0 / VR_RATE_HZ)
    params = load_params()
    ee = np.concatenate([[0.05, 0.0, 0.22], quat_from_matrix(palm_down_rotation(np.array([1.0, 0.0, 0.0])))])
    latencies: list[float] = []
    with UDPPoseEndpoint() as endpoint:
        arm = OperatorArm(endpoint, ik, MappingLimits.from_config(params.teleop), np.array(UR.HOME_Q), params.sim.control_hz)
        port = endpoint.address[1]
        client = subprocess.Popen(
            [sys.executable, "-m", "pipeline.teleop.client", "--port", str(port), "--hz", str(VR_RATE_HZ), "--seconds", str(STREAM_S)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        deadline = time.perf_counter() + STREAM_S + 20
        while client.poll() is None and time.perf_counter() < deadline:
            sample = endpoint.wait_next(0.5)
            if sample is None:
                continue
            arrived = endpoint.last_received_at
            arm.command(sample, ee)
            latencies.append(time.perf_counter() - arrived)
        summary = client.communicate(timeout=10)[0].strip().splitlines()[-1:]
        stats = endpoint.stats()
    return {**_percentiles(latencies[10:]), "endpoint": stats, "client": summary[0] if summary else ""}  # skip warm-up


def main() -> None:
    hand = load_params().sim.hand
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    probe = machine_probe_us()
    ik = ik_timing(hand)
    latency = pose_to_command(hand)
    report = {
        "ik_solve": ik | {"target_median_ms": 1.0, "meets_target": ik["median_ms"] < 1.0},
        "pose_to_command": latency | {"target_p99_ms": 5.0, "meets_target": latency["p99_ms"] < 5.0},
        "notes": "IK: mink QP (daqp), UR3e + hand kinematic model, one solve per 90 Hz input sample. "
        "Latency: UDP loopback, from the endpoint's receive stamp to the joint command, benchmark and "
        "IK pinned to one core, client in its own process on that same core.",
        "machine": {
            "python": platform.python_version(), "cpu_count": os.cpu_count(), "probe_us": probe,
            "probe_us_after": machine_probe_us(), "when": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        },
    }  # fmt: skip
    report["wall_time_s"] = wall_time_s()
    write_report(report, BENCH_TELEOP.report, BENCH_TELEOP.metrics, ("ik_solve.median_ms", "pose_to_command.p99_ms"))
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    exit_on_error(main)
