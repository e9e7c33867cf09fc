"""Any LeRobot `PreTrainedPolicy` with its pre/post processors in the hand or the arm slot.

A checkpoint folder (`.../pretrained_model`, as `pipeline.policies.train` and `lerobot-train`
write it) is loaded once per process; each tick the env observation becomes the features the
policy was trained on (`pipeline.data.recording.observation_features`, the same code that recorded
its dataset: hand-only state for a hand policy, [arm | hand] for an arm-hand one), goes through
the preprocessor, `select_action` (which replans a chunk every `n_action_steps`) and the
postprocessor. For DexVLA the slot plans itself: a chunk's first `n_action_steps` actions are
post-processed together when it is planned (the same bits as LeRobot's per-tick path, tested), and
the ticks between read nothing (`reads_observation`: no render, no taxels). A policy that reads `observation.tactile.latent` gets it from the tactile latent step
in its preprocessor (`pipeline.policies.tactile_features`), the same featurisation that wrote its
training dataset: the step saved with the checkpoint, or one built from `tactile_encoder` and put
first. DexGrasp-VLA is the hand case. For pi_uni in both slots, load it once
(`load_policy`) and wrap that one object in `ArmView` and `HandView`: the two views then share one
action per observation (the registry factories each load their own wrapper, for one slot).
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pipeline.data.recording import observation_features
from pipeline.data.schema import ACTION, OBS_IMAGES_PREFIX, OBS_STATE, OBS_TACTILE_LATENT
from pipeline.errors import ConfigError
from pipeline.policies.dexvla import DexVLAPolicy
from pipeline.policies.tactile_features import TactileLatentStep, find_step, with_step
from pipeline.sim.hands.spec import HandSpec

ARM_DOF = 6


# Room for every checkpoint one worker meets: an evaluation runs its contenders in turn on each trial
# (hand_vla_eval: five VLAs), and a cache smaller than the cycle misses on every load (0.2-0.4 s each).
LOADED_POLICIES = 16


@functools.lru_cache(maxsize=LOADED_POLICIES)
def _load(path: str, mtime_ns: int) -> tuple[Any, Any, Any]:
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    config = PreTrainedConfig.from_pretrained(path)
    policy = get_policy_class(config.type).from_pretrained(path)
    policy.eval()
    pre, post = make_pre_post_processors(policy.config, pretrained_path=path)
    return policy, pre, post


def _seed_noise(policy: Any, seed: int) -> None:
    """Seed the generator the policy's noise comes from. On the CPU that is the default generator alone:
    `torch.manual_seed` would also queue a seed for every accelerator backend (~0.25 ms a chunk, with a
    stack trace per backend), which a CPU rollout never reads."""
    device = next(iter(policy.parameters()), torch.empty(0)).device
    if device.type == "cpu":
        torch.default_generator.manual_seed(seed)
    else:
        torch.manual_seed(seed)


class LeRobotPolicy:
    """One LeRobot policy stepping on env observations; `act(obs)` gives its whole action (A,) float64.

    task: the language instruction given with every frame. A policy that reads `observation.tactile.latent`
    needs a `TactileLatentStep` in `preprocessor` (see `load_policy`); the frame then carries the raw
    taxels, which that step turns into latents.
    """

    def __init__(self, policy: Any, preprocessor: Any, postprocessor: Any, task: str) -> None:
        self.policy, self.pre, self.post, self.task = policy, preprocessor, postprocessor, task
        features = dict(policy.config.input_features)
        self.cameras = tuple(k.removeprefix(OBS_IMAGES_PREFIX) for k in features if k.startswith(OBS_IMAGES_PREFIX))
        self.keys = tuple(features)
        self.latent_step = find_step(preprocessor)
        if OBS_TACTILE_LATENT in features and self.latent_step is None:
            raise ConfigError(
                f"this policy reads {OBS_TACTILE_LATENT!r} and its preprocessor has no {TactileLatentStep.__name__}: "
                "pass tactile_encoder= (models/tactile_ae/encoder.pt)"
            )
        self.frame_keys = self.keys  # what a frame carries: the inputs, raw taxels in place of the latents the step computes
        if (step := self.latent_step) is not None and step.latent_key in features:
            self.frame_keys = tuple(dict.fromkeys([*(k for k in self.keys if k != step.latent_key), step.raw_key]))
        self.action_dim = int(policy.config.output_features[ACTION].shape[0])
        self._generator = torch.Generator()
        self._last: tuple[Mapping[str, np.ndarray], np.ndarray] | None = None  # the observation itself: a freed one's id can be reused
        # DexVLA replans a chunk every n_action_steps and queues its first n: here the n are post-processed
        # together when planned (the unnormaliser is element-wise: each gets the bits it gets alone), not one
        # LeRobot pipeline call per tick. Any other policy keeps its own select_action.
        self._chunked = isinstance(policy, DexVLAPolicy)
        self._planned: deque[np.ndarray] = deque()

    def reset(self, seed: int | None = None) -> None:
        """Drop the planned chunk; `seed` re-seeds the flow-matching noise."""
        self.policy.reset()
        self._planned.clear()
        self._last = None
        if seed is not None:
            self._generator.manual_seed(int(seed))

    def reads_observation(self) -> bool:
        """Whether the next `act` reads the observation: a chunked policy (DexVLA) reads it only when
        its queue of planned actions is empty; a rollout renders the cameras only then."""
        if self._chunked:
            return not self._planned
        queue = getattr(self.policy, "_action_queue", None)
        return queue is None or len(queue) == 0

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The policy's (A,) action for this observation, computed once per observation object (the arm
        and hand views of one policy read the same tick)."""
        if self._last is not None and self._last[0] is obs:
            return self._last[1]
        if self._chunked:
            if not self._planned:
                self._plan(obs)
            out = self._planned.popleft()
            self._last = (obs, out)
            return out
        if not self.reads_observation():  # the next planned action: no frame to build, no noise to draw
            action = self.post(self.policy.select_action({}))
        else:
            frame = self._frame(obs)
            with torch.random.fork_rng(devices=[]):
                _seed_noise(self.policy, int(torch.randint(0, 2**31 - 1, (1,), generator=self._generator)))
                action = self.post(self.policy.select_action(self.pre(frame)))
        out = action.reshape(-1).detach().cpu().numpy().astype(np.float64)
        self._last = (obs, out)
        return out

    def _plan(self, obs: Mapping[str, np.ndarray]) -> None:
        """A DexVLA chunk for this observation: its first n_action_steps actions, post-processed, queued."""
        frame = self._frame(obs)
        with torch.random.fork_rng(devices=[]):
            _seed_noise(self.policy, int(torch.randint(0, 2**31 - 1, (1,), generator=self._generator)))
            chunk = self.policy.predict_action_chunk(self.pre(frame))[:, : self.policy.config.n_action_steps]
            actions = self.post(chunk)  # (1, n, A)
        self._planned.extend(actions[0].detach().cpu().numpy().astype(np.float64))

    def _frame(self, obs: Mapping[str, np.ndarray]) -> dict[str, Any]:
        arm = "arm_qpos" in obs and int(self.policy.config.input_features[OBS_STATE].shape[0]) == ARM_DOF + len(obs["hand_qpos"])
        features = observation_features(obs, arm=arm, cameras=self.cameras)
        missing = [k for k in self.frame_keys if k not in features]
        if missing:
            raise ConfigError(f"the policy reads {missing}, which the env observation does not give (render the cameras?)")
        frame: dict[str, Any] = {"task": self.task}
        for k in self.frame_keys:
            v = np.asarray(features[k])
            if k.startswith(OBS_IMAGES_PREFIX):  # HWC uint8 -> CHW float in [0, 1], as LeRobot datasets give them
                frame[k] = torch.from_numpy(np.ascontiguousarray(v.transpose(2, 0, 1))).float() / 255.0
            else:
                frame[k] = torch.from_numpy(v.astype(np.float32))
        return frame


class HandView:
    """The hand part of a LeRobot policy's action as a HandPolicy (its last n_hand dims)."""

    name = "lerobot"

    def __init__(self, policy: LeRobotPolicy, n_hand: int) -> None:
        if policy.action_dim not in (n_hand, ARM_DOF + n_hand):
            raise ConfigError(f"a policy with {policy.action_dim}-dim actions cannot drive a {n_hand}-joint hand")
        self.policy, self.n_hand = policy, n_hand

    def reset(self, seed: int | None = None) -> None:
        self.policy.reset(seed)

    def reads_observation(self) -> bool:
        return self.policy.reads_observation()

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        return self.policy.act(obs)[-self.n_hand :]


class ArmView:
    """The arm part ([arm | hand] actions: the first 6 dims) of an arm-hand LeRobot policy as an ArmPolicy."""

    name = "lerobot"

    def __init__(self, policy: LeRobotPolicy, n_hand: int) -> None:
        if policy.action_dim != ARM_DOF + n_hand:
            raise ConfigError(f"an arm policy needs [arm ({ARM_DOF}) | hand ({n_hand})] actions, this one has {policy.action_dim}")
        self.policy = policy

    def reset(self, seed: int | None = None) -> None:
        self.policy.reset(seed)

    def reads_observation(self) -> bool:
        return self.policy.reads_observation()

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        return self.policy.act(obs)[:ARM_DOF]


def load_policy(path: str | Path, task: str, tactile_encoder: str | Path | None = None, seed: int = 0) -> LeRobotPolicy:
    """The policy saved at `path` (loaded once per process), ready to step; `seed` seeds its noise.

    tactile_encoder: the tactile autoencoder checkpoint, for a policy that reads latents and whose
    preprocessor has no tactile latent step of its own (it is put first). If it has one, a
    `tactile_encoder` must be the same file (same sha256): a policy never reads another AE's latents.
    """
    p = Path(path)
    if not (p / "config.json").is_file():
        raise ConfigError(f"{p}: not a LeRobot pretrained_model folder (no config.json); point at a checkpoint's pretrained_model/")
    policy, pre, post = _load(str(p.resolve()), (p / "config.json").stat().st_mtime_ns)
    if OBS_TACTILE_LATENT in policy.config.input_features and tactile_encoder is not None:
        step, own = TactileLatentStep.from_checkpoint(tactile_encoder), find_step(pre)
        if own is None:
            pre = with_step(pre, step)
        elif own.checkpoint_sha256 != step.checkpoint_sha256:
            raise ConfigError(
                f"{p}: the policy was saved with tactile autoencoder sha256 {own.short_digest}..., "
                f"{tactile_encoder} is {step.short_digest}...; drop tactile_encoder= or pass the autoencoder it was trained with"
            )
    out = LeRobotPolicy(policy, pre, post, task)
    out.reset(seed)
    return out


def make_hand_policy(hand: HandSpec, dt: float, seed: int = 0, *, path: str | Path, task: str, tactile_encoder: str | Path | None = None) -> HandView:
    """Registry factory (hand slot, `lerobot`): DexGrasp-VLA or any LeRobot policy whose action ends with the hand's joints."""
    return HandView(load_policy(path, task, tactile_encoder, seed), hand.n_actuators)


def make_arm_policy(hand: HandSpec, dt: float, seed: int = 0, *, path: str | Path, task: str, tactile_encoder: str | Path | None = None) -> ArmView:
    """Registry factory (arm slot, `lerobot`): the arm part of an arm-hand LeRobot policy such as pi_uni."""
    return ArmView(load_policy(path, task, tactile_encoder, seed), hand.n_actuators)
