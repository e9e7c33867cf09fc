"""Simulated VR operator: a person with a VR controller doing a pick-and-place through the relative
motion mapping, as a 90 Hz stream of controller poses and buttons.

A model, not a person. It plans in the robot's world (where it wants the robot hand to be) and
moves the controller so the mapping T_robot,t = T_robot,0 (T_VR,0^-1 T_VR,t) puts the hand there,
which is what a person watching the robot does. Human traits: a reaction delay before every
movement, minimum-jerk segments whose duration grows with distance, overshoot and correction on the
long reaches, tremor on the controller, a misjudged pre-grasp (small always, large sometimes), and
re-attempts when a grasp visibly fails. The task: engage, reach above the object, descend to the
pre-grasp, wait for the hand to close, lift, carry above the target region, lower, press release,
wait for the hand to open, retreat, done.

Variants: `shared` (the operator drives only the arm; a hand copilot closes and opens the hand)
and `full` teleoperation (the operator also drives the 12 finger joints through retargeted hand
tracking, closing by eye with no tactile feedback: pipeline/teleop/hand_teleop.py).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pipeline.control.grasp_planner import top_down_pregrasp
from pipeline.control.trajectory import inverse, minimum_jerk, slerp, to_matrix, to_pose
from pipeline.operators.hand_teleop import HandTeleoperator, HandTeleopParams
from pipeline.operators.tremor import Tremor
from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.physics import quat_from_axis_angle
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, OperatorView, VRSample

VARIANTS = ("shared", "full")
GRASP_FAILED_HAND_RISE_M = 0.04  # the hand has risen this much ...
GRASP_FAILED_OBJECT_RISE_M = 0.015  # ... and the object less than this: the operator sees the grasp failed
DROPPED_M = 0.03  # during the carry the object fell this far below the hand: the operator gives up
PLACE_CLEARANCE_M = 0.008  # object bottom above the table when the operator presses release


@dataclass(frozen=True)
class VROperatorParams:
    """One episode's operator (sampled per episode from params.yaml `teleop_demo.operator` ranges)."""

    reaction_delay_s: float = 0.3  # before each new movement
    mean_speed_m_s: float = 0.18  # average hand speed over a reach (a minimum-jerk peak is 1.875x)
    min_segment_s: float = 0.5
    overshoot: float = 0.06  # fraction of a long reach overshot, then corrected
    correction_s: float = 0.3
    hover_m: float = 0.08  # above the pre-grasp before descending
    lift_m: float = 0.10
    grasp_wait_s: float = 2.5  # longest wait for the hand to close before lifting anyway
    release_wait_s: float = 1.5
    watch_s: float = 1.0  # after retreating, how long the operator looks before ending the session
    position_error_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # misjudged pre-grasp (every attempt)
    misjudge_m: float = 0.0  # an extra horizontal misjudgement of the first attempt (0 = none)
    max_attempts: int = 3
    tremor_m: float = 0.001
    tremor_hz: float = 8.0
    vr_yaw_deg: float = 0.0  # how the VR room frame is turned against the robot's world (the mapping hides it)
    round_grasp_along_reach: bool = False  # a round object: fingers along the reach, not its invisible body axis (grasp_planner)

    def as_dict(self) -> dict:
        return asdict(self)


def sample_params(rng: np.random.Generator, ranges: dict[str, tuple[float, float]]) -> VROperatorParams:
    """One operator, uniform within `ranges` (TeleopDemoConfig.operator_ranges()); with probability
    `misjudge_prob` the first pre-grasp is misjudged by a distance in `misjudge_m`."""
    r = {k: tuple(v) for k, v in ranges.items() if k != "misjudge_prob"}
    misjudge = float(rng.uniform(*r["misjudge_m"])) if rng.random() < float(ranges["misjudge_prob"]) else 0.0
    return VROperatorParams(
        reaction_delay_s=float(rng.uniform(*r["reaction_delay_s"])),
        mean_speed_m_s=float(rng.uniform(*r["mean_speed_m_s"])),
        overshoot=float(rng.uniform(*r["overshoot"])),
        position_error_m=(*(float(v) for v in rng.uniform(*r["position_error_m"], size=2)), 0.0),
        misjudge_m=misjudge,
        tremor_m=float(rng.uniform(*r["tremor_m"])),
        tremor_hz=float(rng.uniform(*r["tremor_hz"])),
        vr_yaw_deg=float(rng.uniform(-180.0, 180.0)),
    )


class _Segment:
    """A minimum-jerk move of the hand pose (position and orientation) with overshoot and correction."""

    def __init__(self, a: np.ndarray, b: np.ndarray, t0: float, duration: float, overshoot: float, correction_s: float) -> None:
        self.a, self.b, self.t0, self.T = a.copy(), b.copy(), t0, duration
        self.over = (b[:3] - a[:3]) * overshoot
        self.Tc = correction_s if overshoot > 0 else 0.0

    @property
    def end(self) -> float:
        return self.t0 + self.T + self.Tc

    def __call__(self, t: float) -> np.ndarray:
        u = (t - self.t0) / self.T
        s = minimum_jerk(u)
        pos = self.a[:3] + (self.b[:3] + self.over - self.a[:3]) * s
        if self.Tc > 0 and t > self.t0 + self.T:
            pos = pos - self.over * minimum_jerk((t - self.t0 - self.T) / self.Tc)
        return np.concatenate([pos, slerp(self.a[3:], self.b[3:], s)])


class SimulatedVROperator:
    """An `OperatorInput`: `read(view)` returns the controller sample of the next 1/90 s."""

    rate_hz = VR_RATE_HZ

    def __init__(
        self, params: VROperatorParams, hand: HandSpec, object_size: tuple[float, float, float], rng: np.random.Generator,
        variant: str = "shared", hand_teleop: HandTeleopParams | None = None, arm_base_xy: tuple[float, float] = (0.0, 0.0),
    ) -> None:  # fmt: skip
        if variant not in VARIANTS:
            raise ValueError(f"unknown operator variant {variant!r}; known: {', '.join(VARIANTS)}")
        self.p, self.hand, self.variant = params, hand, variant
        self.object_size = tuple(float(v) for v in object_size)
        self.dt = 1.0 / self.rate_hz
        self.arm_base_xy = np.asarray(arm_base_xy, dtype=float)
        self.rng = rng
        self.tremor = Tremor(rng, params.tremor_m, params.tremor_hz)
        self._fingers = HandTeleoperator(hand, hand_teleop or HandTeleopParams(), rng, self.dt) if variant == "full" else None
        self._open = hand.open_targets()
        self._hand_cmd = self._open.copy()
        self._hand_from = self._open.copy()
        self.t, self.seq = 0.0, 0
        self.phase = "start"
        self.attempts = 0
        self.active_s = 0.0  # time with the clutch engaged
        self.gave_up = False
        self._after_release = "retreat"
        self._seg: _Segment | None = None
        self._phase_t0 = 0.0
        self._seen_closed: float | None = None
        self._T_vr_0: np.ndarray | None = None
        self._T_robot_0: np.ndarray | None = None
        self._desired: np.ndarray | None = None
        self._controller_home = np.array([0.0, 0.0, 1.1, *quat_from_axis_angle((0, 0, 1), np.radians(params.vr_yaw_deg))])

    @property
    def done(self) -> bool:
        return self.phase == "done"

    # ------------------------------------------------------------ the stream

    def read(self, view: OperatorView) -> VRSample:
        self._think(view)
        engage = self.phase not in ("start", "watch", "done")
        pose = self._controller_pose() if self._desired is not None else self._controller_home.copy()
        self.active_s += self.dt if engage else 0.0
        hand = self._hand_command() if self._fingers is not None else None
        buttons = Buttons(engage=engage, release=self.phase == "release")
        sample = VRSample(t=round(self.t, 9), seq=self.seq, pose=pose, buttons=buttons, hand=hand)
        self.t += self.dt
        self.seq += 1
        return sample

    def _controller_pose(self) -> np.ndarray:
        """The controller pose that maps to the desired robot hand pose: T_VR = T_VR,0 T_robot,0^-1 T_desired."""
        assert self._T_vr_0 is not None and self._T_robot_0 is not None and self._desired is not None
        pose = to_pose(self._T_vr_0 @ inverse(self._T_robot_0) @ to_matrix(self._desired))
        pose[:3] += self.tremor(self.t)
        return pose

    # ------------------------------------------------------------ the task

    def _think(self, view: OperatorView) -> None:
        p, t = self.p, self.t
        if self.phase == "start":
            if t >= p.reaction_delay_s:  # press engage: the anchors are where things are now
                self._T_vr_0 = to_matrix(self._controller_home)
                self._T_robot_0 = to_matrix(view.ee_pose.astype(float))
                self._desired = view.ee_pose.astype(float).copy()
                self._start_z = float(view.object_pose[2])
                self._plan_attempt(view)
            return
        if self.phase == "done":
            return
        assert self._desired is not None
        if self._seg is not None:
            self._desired = self._seg(t)
            if t < self._seg.end:
                if self.phase == "lift" and self._grasp_failed(view):
                    self._release_then("retry")
                elif self.phase == "carry" and self._dropped(view):
                    self.gave_up = True
                    self._release_then("retreat")
                return
        settled = t - (self._seg.end if self._seg is not None else self._phase_t0)  # time since the last move ended
        in_phase = t - self._phase_t0
        if self.phase == "reach":
            self._move("descend", self.pregrasp, overshoot=False)
        elif self.phase == "descend":
            self._enter("grasp")
            self._seen_closed = None
            if self._fingers is not None:
                self._fingers.reset()
        elif self.phase == "grasp":
            if view.hand_closed and in_phase > 0.4 and self._seen_closed is None:
                self._seen_closed = t
            seen = self._seen_closed is not None and t - self._seen_closed >= p.reaction_delay_s
            if seen or in_phase >= p.grasp_wait_s:
                lifted = self.pregrasp.copy()
                lifted[2] += p.lift_m
                self._hand_at_grasp_z = float(view.ee_pose[2])
                self._move("lift", lifted, overshoot=False, delay=0.0)
        elif self.phase == "lift":
            if self._grasp_failed(view):
                self._release_then("retry")
            else:
                self._object_in_hand = view.object_pose[:3].astype(float) - view.ee_pose[:3].astype(float)
                self._move("carry", self._carry_pose(view), overshoot=True)
        elif self.phase == "carry":
            if self._dropped(view):
                self.gave_up = True
                self._release_then("retreat")
            else:
                place = self._desired.copy()
                place[2] -= max(0.0, float(view.object_pose[2]) - self._start_z - PLACE_CLEARANCE_M)
                self._move("lower", place, overshoot=False)
        elif self.phase == "lower":
            if settled >= p.reaction_delay_s:
                self._release_then("retreat")
        elif self.phase == "release":
            if (view.hand_open and in_phase > 0.3) or in_phase >= p.release_wait_s:
                if self._after_release == "retry":
                    self._plan_attempt(view)
                else:
                    up = self._desired.copy()
                    up[2] += p.hover_m
                    self._move("retreat", up, overshoot=False, delay=0.0)
        elif self.phase == "retreat":
            self._enter("watch")
        elif self.phase == "watch":  # look at the outcome before ending the session
            if in_phase >= p.watch_s:
                self._enter("done")

    def _plan_attempt(self, view: OperatorView) -> None:
        """Judge the pre-grasp from what the operator sees of the object, then reach above it."""
        p = self.p
        self.attempts += 1
        away_from_arm = view.object_pose[:3].astype(float) - np.array([*self.arm_base_xy, 0.0])
        pregrasp = top_down_pregrasp(self.hand, view.object_pose.astype(float), self.object_size, away_from_arm, p.round_grasp_along_reach)
        pregrasp[:3] += np.asarray(p.position_error_m)
        if self.attempts == 1 and p.misjudge_m > 0:
            angle = self.rng.uniform(-np.pi, np.pi)
            pregrasp[:2] += p.misjudge_m * np.array([np.cos(angle), np.sin(angle)])
        self.pregrasp = pregrasp
        above = pregrasp.copy()
        above[2] += p.hover_m
        self._move("reach", above, overshoot=True)

    def _grasp_failed(self, view: OperatorView) -> bool:
        rose = float(view.ee_pose[2]) - self._hand_at_grasp_z
        return rose > GRASP_FAILED_HAND_RISE_M and float(view.object_pose[2]) - self._start_z < GRASP_FAILED_OBJECT_RISE_M

    def _carry_pose(self, view: OperatorView) -> np.ndarray:
        assert view.target_region is not None and self._desired is not None
        x, y, _ = view.target_region
        pose = self._desired.copy()
        pose[:2] = np.array([x, y]) - self._object_in_hand[:2]
        return pose

    def _dropped(self, view: OperatorView) -> bool:
        now = view.object_pose[:3].astype(float) - view.ee_pose[:3].astype(float)
        return float(self._object_in_hand[2] - now[2]) > DROPPED_M

    def _release_then(self, after: str) -> None:
        """Press release (the hand opens) and hold still; then retry the grasp or retreat."""
        if after == "retry" and self.attempts >= self.p.max_attempts:
            self.gave_up, after = True, "retreat"
        self._after_release = after
        self._enter("release")
        self._hand_from = self._hand_cmd.copy()

    # ------------------------------------------------------------ motion

    def _enter(self, phase: str) -> None:
        self.phase, self._phase_t0 = phase, self.t
        self._seg = None

    def _move(self, phase: str, goal: np.ndarray, overshoot: bool, delay: float | None = None) -> None:
        assert self._desired is not None
        p = self.p
        start = self.t + (p.reaction_delay_s if delay is None else delay)
        duration = max(p.min_segment_s, float(np.linalg.norm(goal[:3] - self._desired[:3])) / p.mean_speed_m_s)
        self.phase, self._phase_t0 = phase, self.t
        self._seg = _Segment(self._desired, goal, start, duration, p.overshoot if overshoot else 0.0, p.correction_s)

    def _hand_command(self) -> np.ndarray:
        """Full teleoperation: the retargeted finger joints (closed by eye at the pre-grasp, no touch)."""
        assert self._fingers is not None
        if self.phase in ("grasp", "lift", "carry", "lower"):
            self._hand_cmd = self._fingers.act()
        else:  # open back over 0.4 s after a release
            s = minimum_jerk((self.t - self._phase_t0) / 0.4) if self.phase == "release" else 1.0
            self._hand_cmd = self._hand_from + (self._open - self._hand_from) * s
        return self._hand_cmd.copy()
