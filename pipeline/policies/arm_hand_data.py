"""The arm-hand policies' training data: an arm_hand dataset with its `action` in an arm action space and
the tactile latents beside its raw taxels, as a derived LeRobot dataset (pipeline/data/derive.py).

The recorded `action` is [arm joint targets | hand joint targets]; the derived one is [arm action in
`space` (pipeline/control/action_space.py) | the same hand targets], named `arm.<space name>` and
`hand.<joint>`, so a policy trained on it carries its action space in its `action_feature_names`. The
latents come from the tactile autoencoder's processor step, the call a rollout makes
(pipeline/policies/tactile_features.py). Everything else is the source's, videos hard-linked.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.control.action_space import ARM_ACTION_NAMES, ARM_ACTION_UNITS, encode
from pipeline.data.derive import derive_dataset, read_schema
from pipeline.data.read import episode_rows, frame_columns
from pipeline.data.schema import (
    ACTION,
    ARM_PREFIX,
    EE_TARGET,
    HAND_PREFIX,
    OBS_EE_COMMAND_OFFSET,
    OBS_EE_POSE,
    OBS_EFFORT,
    OBS_STATE,
    PRIV_OBJECT_POSE,
    PRIV_TARGET_REGION,
    FeatureSpec,
)
from pipeline.paths import DatasetPaths
from pipeline.policies.state_policy import privileged_features
from pipeline.policies.tactile_features import FEATURISER_VERSION, TactileLatentStep, latent_feature
from pipeline.sim.objects import Catalog

ARM_DOF = 6


def action_feature(space: str, hand_joints: Sequence[str]) -> FeatureSpec:
    """The `action` of an arm-hand dataset in arm action space `space`: (6 + n_hand,) float32."""
    names = tuple(ARM_PREFIX + n for n in ARM_ACTION_NAMES[space]) + tuple(HAND_PREFIX + j for j in hand_joints)
    unit = "rad" if space != "ee_delta" else "m, rad"
    return FeatureSpec(ACTION, "float32", (len(names),), names, unit,
                       f"arm action in space {space} ({ARM_ACTION_UNITS[space]}), then hand joint position targets (rad) [{', '.join(names)}]")  # fmt: skip


def arm_actions(space: str, columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """(n, 6 + n_hand) actions of whole episodes in order (`episode_index` marks them) in `space`."""
    episodes = np.asarray(columns["episode_index"])
    action, state = np.asarray(columns[ACTION]), np.asarray(columns[OBS_STATE])
    out = np.empty_like(action, dtype=np.float32)
    starts = [0, *(np.flatnonzero(np.diff(episodes)) + 1).tolist(), len(episodes)]
    for a, b in zip(starts[:-1], starts[1:]):
        arm = encode(space, action[a:b, :ARM_DOF], state[a:b, :ARM_DOF], columns[OBS_EE_POSE][a:b], columns[EE_TARGET][a:b])
        out[a:b] = np.concatenate([arm, action[a:b, ARM_DOF:]], axis=1)
    return out


def derive_arm_hand_data(
    source: DatasetPaths, out: DatasetPaths, space: str, tactile_checkpoint: str | Path, fingers: Sequence[str], card_info: dict[str, Any],
    *, progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """`source` (an arm_hand dataset) with `action` in `space` and `observation.tactile.latent` added, as `out`;
    returns the validation summary and timings, the autoencoder's identity under `tactile_ae`."""
    step = TactileLatentStep.from_checkpoint(tactile_checkpoint)
    schema = read_schema(source.root)
    hand_joints = [n.removeprefix(HAND_PREFIX) for n in (schema[ACTION].names or ()) if n.startswith(HAND_PREFIX)]
    ae = {"checkpoint": str(tactile_checkpoint), "sha256": step.checkpoint_sha256, "featuriser": f"{TactileLatentStep.__module__} v{FEATURISER_VERSION}"}

    def compute(cols: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {ACTION: arm_actions(space, cols), step.latent_key: step.latents(cols[step.raw_key])}

    summary = derive_dataset(
        source, out, name=Path(out.root).name, added=[latent_feature(fingers, step)], replaced=[action_feature(space, hand_joints)],
        inputs=[ACTION, OBS_STATE, OBS_EE_POSE, EE_TARGET, step.raw_key, "episode_index"], compute=compute,
        card_info={**card_info, "tactile_ae": ae, "action_space": space}, progress=progress,
    )  # fmt: skip
    return {**summary, "tactile_ae": ae, "action_space": space}


PRIVILEGED_COLUMNS = [OBS_STATE, OBS_EE_POSE, OBS_EFFORT, OBS_EE_COMMAND_OFFSET, PRIV_OBJECT_POSE, PRIV_TARGET_REGION, ACTION, EE_TARGET,
                      "episode_index", "frame_index"]  # fmt: skip


def privileged_frames(root: str | Path, catalog: Catalog) -> dict[str, np.ndarray]:
    """Every frame of the arm_hand dataset at `root` as the privileged-state policy reads it: `features`
    (pipeline/policies/state_policy.py's inputs: the object's size from `catalog` by each episode's
    object), `episode_index`, and the raw columns `arm_actions` needs, in episode order."""
    cols = frame_columns(root, PRIVILEGED_COLUMNS)
    objects = {i: row["object_name"] for i, row in enumerate(episode_rows(root))}
    sizes = {name: (r.size_x, r.size_y, r.size_z) for name in set(objects.values()) for r in [catalog.row(name)]}
    size = np.array([sizes[objects[int(e)]] for e in cols["episode_index"]], dtype=np.float64)
    hand = cols[OBS_STATE][:, ARM_DOF:]
    cols["features"] = privileged_features(cols[OBS_EE_POSE], cols[PRIV_OBJECT_POSE], cols[PRIV_TARGET_REGION], hand, cols[OBS_EFFORT],
                                           size, cols[OBS_EE_COMMAND_OFFSET])  # fmt: skip
    return cols


def action_names(space: str, root: str | Path) -> list[str]:
    """The `action` names of the dataset at `root` (an arm_hand dataset) with its arm in `space`."""
    schema = read_schema(root)
    hand = [n.removeprefix(HAND_PREFIX) for n in (schema[ACTION].names or ()) if n.startswith(HAND_PREFIX)]
    return list(action_feature(space, hand).names or ())
