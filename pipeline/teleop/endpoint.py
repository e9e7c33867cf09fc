"""The live operator input: a UDP endpoint that validates VR controller datagrams and serves the latest fresh one.

Wire format (docs/teleop_protocol.md): one UTF-8 JSON object per datagram,
`{"v": 1, "seq": int, "t": float, "pose": [x, y, z, qw, qx, qy, qz], "buttons": {"engage": bool,
"release": bool, "handback": bool}, "hand": [float, ...]}` (`hand` only in full teleoperation,
`handback` optional: it gives the arm back to a policy the operator took over from). `decode` rejects anything
else with a `MessageError` whose `reason` is "malformed" or "out_of_range"; `UDPPoseEndpoint` counts each.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any, Self

import numpy as np

from pipeline.errors import DexcopilotError
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, OperatorView, VRSample

WIRE_VERSION = 1
MAX_DATAGRAM_BYTES = 8 * 1024  # a full-teleop sample is ~0.5 KiB; anything far bigger is not ours
MAX_POSITION_M = 3.0  # per axis: a room-scale VR space; further is a tracking glitch or a unit error
QUAT_NORM_TOL = 0.05  # |q| in 1 +- this is rounding (then normalised); further is a broken pose
MAX_HAND_RAD = 2.0 * math.pi  # a joint target beyond one turn is a degrees/radians mix-up
MAX_SEQ = 2**63 - 1  # fits the int64 counters a sender in another language would use
DEFAULT_STALE_S = 0.100  # ~9 samples missed at 90 Hz: the operator's stream is gone, hold the arm
DEFAULT_RESYNC_S = 1.0  # after this long silent, a lower seq is a restarted sender, not a late datagram
# A seq further ahead than this (60 s of samples at 90 Hz) while the stream is live is a stray
# datagram, not a gap: accepting it would reject the real stream as out of order until a resync.
MAX_SEQ_JUMP = 5400
REASONS = ("malformed", "out_of_range")
COUNTERS = ("received", "accepted", "malformed", "out_of_order", "out_of_range", "stale_events")

_TOP_KEYS = frozenset({"v", "seq", "t", "pose", "buttons"})
_OPTIONAL_KEYS = frozenset({"hand"})
_BUTTON_KEYS = frozenset({"engage", "release"})
_OPTIONAL_BUTTONS = frozenset({"handback"})
_POLL_S = 0.05  # the receive loop's socket timeout: how soon close() is noticed (not a latency)


class MessageError(DexcopilotError, ValueError):
    """A datagram that is not a valid sample; `reason` is "malformed" (not the schema: bad JSON,
    missing/extra keys, wrong types or lengths, wrong version) or "out_of_range" (the schema, but a
    value no real controller sends: non-finite, too far, non-unit quaternion, hand beyond limits)."""

    def __init__(self, reason: str, detail: str) -> None:
        if reason not in REASONS:
            raise ValueError(f"reason must be one of {REASONS}, got {reason!r}")
        self.reason, self.detail = reason, detail
        super().__init__(f"{reason} datagram: {detail}")

    def __reduce__(self) -> tuple:
        return (type(self), (self.reason, self.detail))


def encode(sample: VRSample) -> bytes:
    """The datagram for `sample` (pose (7,), hand (n_hand,) or None). Raises MessageError
    ("out_of_range") for non-finite values: strict JSON has no NaN, and the endpoint would drop it."""
    msg: dict[str, Any] = {
        "v": WIRE_VERSION,
        "seq": int(sample.seq),
        "t": float(sample.t),
        "pose": [float(x) for x in np.asarray(sample.pose, dtype=float).reshape(-1)],
        "buttons": {"engage": bool(sample.buttons.engage), "release": bool(sample.buttons.release)},
    }
    if sample.buttons.handback:
        msg["buttons"]["handback"] = True
    if sample.hand is not None:
        msg["hand"] = [float(x) for x in np.asarray(sample.hand, dtype=float).reshape(-1)]
    try:
        return json.dumps(msg, separators=(",", ":"), allow_nan=False).encode("utf-8")
    except ValueError as e:
        raise MessageError("out_of_range", f"cannot encode a non-finite value ({e})") from None


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    # json.loads would keep the last of two "pose" keys silently; a sender that does that is broken
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise MessageError("malformed", f"duplicate key {k!r}")
        out[k] = v
    return out


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)  # JSON true is not a coordinate


def _numbers(value: Any, name: str, length: int | None) -> np.ndarray:
    if not isinstance(value, list) or not all(_is_number(x) for x in value):
        raise MessageError("malformed", f"{name!r} must be a list of numbers")
    if length is not None and len(value) != length:
        raise MessageError("malformed", f"{name!r} has {len(value)} values, expected {length}")
    if not value:
        raise MessageError("malformed", f"{name!r} is empty")
    try:
        return np.array(value, dtype=float)
    except OverflowError:  # an integer literal too big for a float
        raise MessageError("out_of_range", f"{name!r} has a value too large") from None


def decode(data: bytes, n_hand: int | None = None) -> VRSample:
    """The sample in datagram `data`, validated: pose (7,) with a unit quaternion, hand (n_hand,).

    `n_hand`: the hand's joint count in full teleoperation (then `hand` is required, with exactly
    that many values); None accepts a sample with or without `hand`. Raises MessageError.
    """
    if len(data) > MAX_DATAGRAM_BYTES:
        raise MessageError("malformed", f"datagram of {len(data)} bytes exceeds {MAX_DATAGRAM_BYTES}")
    try:
        msg = json.loads(data.decode("utf-8"), object_pairs_hook=_no_duplicates)
    except MessageError:
        raise
    except (UnicodeDecodeError, ValueError, RecursionError) as e:  # RecursionError: "[[[[..." nesting
        raise MessageError("malformed", f"not UTF-8 JSON ({type(e).__name__})") from None
    if not isinstance(msg, dict):
        raise MessageError("malformed", f"top level must be an object, got {type(msg).__name__}")

    # Schema first: a message with the wrong shape is malformed whatever its values.
    keys = set(msg)
    if missing := _TOP_KEYS - keys:
        raise MessageError("malformed", f"missing key(s) {sorted(missing)}")
    if extra := keys - _TOP_KEYS - _OPTIONAL_KEYS:
        raise MessageError("malformed", f"unknown key(s) {sorted(extra)}")
    version = msg["v"]
    if not isinstance(version, int) or isinstance(version, bool) or version != WIRE_VERSION:
        raise MessageError("malformed", f"version {version!r}, this endpoint speaks {WIRE_VERSION}")
    seq, t = msg["seq"], msg["t"]
    if not isinstance(seq, int) or isinstance(seq, bool):
        raise MessageError("malformed", "'seq' must be an integer")
    if not _is_number(t):
        raise MessageError("malformed", "'t' must be a number")
    pose = _numbers(msg["pose"], "pose", 7)
    buttons = msg["buttons"]
    if not isinstance(buttons, dict) or not _BUTTON_KEYS <= set(buttons) <= _BUTTON_KEYS | _OPTIONAL_BUTTONS:
        raise MessageError(
            "malformed", f"'buttons' must be an object with {sorted(_BUTTON_KEYS)} and optionally {sorted(_OPTIONAL_BUTTONS)}"
        )
    if not all(isinstance(b, bool) for b in buttons.values()):
        raise MessageError("malformed", "buttons must be true/false")
    hand: np.ndarray | None = None
    if "hand" in msg:
        hand = _numbers(msg["hand"], "hand", n_hand)
    elif n_hand is not None:
        raise MessageError("malformed", f"'hand' ({n_hand} joint targets) is required in full teleoperation")

    # Values: the schema holds, but is this a pose a real controller could send?
    if not 0 <= seq <= MAX_SEQ:
        raise MessageError("out_of_range", f"seq {seq} outside [0, 2^63)")
    try:
        t = float(t)
    except OverflowError:
        raise MessageError("out_of_range", "'t' too large") from None
    if not math.isfinite(t):
        raise MessageError("out_of_range", "'t' is not finite")
    if not np.isfinite(pose).all():
        raise MessageError("out_of_range", "pose has a non-finite value")
    if (np.abs(pose[:3]) > MAX_POSITION_M).any():
        raise MessageError("out_of_range", f"position {pose[:3].tolist()} beyond +-{MAX_POSITION_M} m")
    norm = float(np.linalg.norm(pose[3:]))
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise MessageError("out_of_range", f"quaternion norm {norm:.4f} not within 1 +- {QUAT_NORM_TOL}")
    pose[3:] /= norm
    if hand is not None:
        if not np.isfinite(hand).all():
            raise MessageError("out_of_range", "hand has a non-finite value")
        if (np.abs(hand) > MAX_HAND_RAD).any():
            raise MessageError("out_of_range", f"hand joint target beyond +-{MAX_HAND_RAD:.4f} rad")
        hand.setflags(write=False)
    # Read-only: read() hands the same sample to every tick until a newer one arrives.
    pose.setflags(write=False)
    pressed = Buttons(engage=buttons["engage"], release=buttons["release"], handback=buttons.get("handback", False))
    return VRSample(t=t, seq=seq, pose=pose, buttons=pressed, hand=hand)


class UDPPoseEndpoint:
    """An `OperatorInput` fed by a VR app over UDP: `read()` is the latest valid sample, or None when
    the stream is stale (nothing accepted for more than `stale_s`), so the loop holds the arm.

    Binds at construction (`address` is known at once); `start()` (or `with`) starts the receive
    thread. `n_hand`: the hand's joint count in full teleoperation (None: handheld, hand optional).
    `clock`: the time source for receive stamps and the watchdog (time.perf_counter; inject one to
    test the watchdog). `resync_after_s`: after this long without an accepted sample, a lower seq is
    taken as a restarted sender rather than rejected as out of order (None: never).
    """

    rate_hz: float = VR_RATE_HZ

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        n_hand: int | None = None,
        stale_s: float = DEFAULT_STALE_S,
        resync_after_s: float | None = DEFAULT_RESYNC_S,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if n_hand is not None and n_hand < 1:
            raise ValueError(f"n_hand must be None (handheld) or >= 1, got {n_hand}")
        if not stale_s > 0:
            raise ValueError(f"stale_s must be > 0, got {stale_s}")
        if resync_after_s is not None and resync_after_s < stale_s:
            raise ValueError(f"resync_after_s ({resync_after_s}) must be >= stale_s ({stale_s})")
        self.n_hand, self.stale_s, self.resync_after_s = n_hand, float(stale_s), resync_after_s
        self._clock = clock
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as e:
            self._sock.close()
            raise OSError(e.errno, f"cannot bind the teleop endpoint to {host}:{port}: {e.strerror}") from e
        self._sock.settimeout(_POLL_S)
        self._cond = threading.Condition()
        self._counts = dict.fromkeys(COUNTERS, 0)
        self._latest: VRSample | None = None
        self._latest_at = -math.inf
        self._fresh = False  # the watchdog's state: the last transition it saw (counts fresh -> stale)
        self._returned_seq: int | None = None  # seq of the sample read()/wait_next() last returned
        self._returned_at: float | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- lifecycle --------------------------------------------------------------------------------

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) actually bound: the ephemeral port when constructed with port=0."""
        host, port = self._sock.getsockname()[:2]
        return host, port

    def start(self) -> Self:
        """Start the receive thread (idempotent); returns self."""
        if self._stop.is_set():
            raise RuntimeError("this endpoint is closed; make a new one")
        if self._thread is None:
            name = f"teleop-udp:{self.address[1]}"
            self._thread = threading.Thread(target=self._receive_loop, name=name, daemon=True)
            self._thread.start()
        return self

    def close(self) -> None:
        """Stop the receive thread and release the port (idempotent); wakes any wait_next()."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2 * _POLL_S + 1.0)
        self._sock.close()
        with self._cond:
            self._cond.notify_all()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def _receive_loop(self) -> None:
        while not self._stop.is_set():
            try:
                # One byte over the limit: a longer datagram is truncated to that and then rejected.
                data = self._sock.recv(MAX_DATAGRAM_BYTES + 1)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():  # the socket was closed under us by close()
                    return
                time.sleep(_POLL_S)  # a transient socket error: keep serving, don't spin
                continue
            self.handle(data)

    # -- ingest -----------------------------------------------------------------------------------

    def handle(self, data: bytes, received_at: float | None = None) -> bool:
        """Validate one datagram as if it had just arrived (at `received_at`, default the clock) and
        keep it if accepted. The receive loop calls this; tests and replays may call it directly.
        Never raises on bad data: it is counted by reason. Returns whether it was accepted."""
        now = self._clock() if received_at is None else received_at
        try:
            sample: VRSample | None = decode(data, self.n_hand)
            reason = None
        except MessageError as e:
            sample, reason = None, e.reason
        except Exception:  # noqa: BLE001 -- a decoder bug must not kill the stream: count it as bad
            sample, reason = None, "malformed"
        with self._cond:
            self._counts["received"] += 1
            if sample is None:
                self._counts[reason or "malformed"] += 1
                return False
            gap = now - self._latest_at
            restarted = self.resync_after_s is not None and gap > self.resync_after_s
            if self._latest is not None and sample.seq <= self._latest.seq:
                if not restarted:
                    self._counts["out_of_order"] += 1
                    return False
                self._returned_seq = None  # a new stream: its first sample is "newer" for wait_next
            elif self._latest is not None and sample.seq - self._latest.seq > MAX_SEQ_JUMP and not restarted:
                self._counts["out_of_order"] += 1  # a stray seq far ahead of the live stream
                return False
            if self._fresh and gap > self.stale_s:  # went stale and nobody polled in between
                self._counts["stale_events"] += 1
            self._latest, self._latest_at, self._fresh = sample, now, True
            self._counts["accepted"] += 1
            self._cond.notify_all()
            return True

    # -- OperatorInput ----------------------------------------------------------------------------

    def _check_stale(self, now: float) -> bool:
        # Caller holds the lock. The watchdog is evaluated lazily, on every query and every accept,
        # which counts each fresh -> stale transition exactly once without a timer thread.
        stale = now - self._latest_at > self.stale_s
        if stale and self._fresh:
            self._fresh = False
            self._counts["stale_events"] += 1
        return stale

    def read(self, view: OperatorView | None = None) -> VRSample | None:
        """The latest accepted sample if it arrived within `stale_s`, else None (hold the arm and
        treat the clutch as released). The same sample is returned until a newer one arrives.
        `view` is unused: a person, not this endpoint, looks at the scene."""
        with self._cond:
            if self._latest is None or self._check_stale(self._clock()):
                return None
            return self._take()

    def _take(self) -> VRSample:
        assert self._latest is not None
        self._returned_seq, self._returned_at = self._latest.seq, self._latest_at
        return self._latest

    def wait_next(self, timeout_s: float) -> VRSample | None:
        """Block until a sample newer than the one last returned (by read or wait_next) is accepted,
        and return it; None after `timeout_s` (real seconds) or when closed. For latency benchmarks:
        `last_received_at` is then its receive stamp."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not self._stop.is_set():
                if self._latest is not None and (self._returned_seq is None or self._latest.seq > self._returned_seq):
                    return self._take()
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)
            return None

    @property
    def last_received_at(self) -> float | None:
        """Receive stamp (the clock's, perf_counter by default) of the sample last returned; None before any."""
        with self._cond:
            return self._returned_at

    @property
    def stale(self) -> bool:
        """True when no sample was accepted within `stale_s` (also before the first one)."""
        with self._cond:
            return self._check_stale(self._clock())

    def age_s(self) -> float:
        """Seconds since the latest accepted sample arrived; inf before the first."""
        with self._cond:
            now = self._clock()
            self._check_stale(now)
            return now - self._latest_at

    def stats(self) -> dict[str, int]:
        """Counters: received (all datagrams) = accepted + malformed + out_of_order + out_of_range;
        stale_events = transitions fresh -> stale so far."""
        with self._cond:
            self._check_stale(self._clock())
            return dict(self._counts)
