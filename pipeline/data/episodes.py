"""Staging area for resumable collection: one atomically written, compressed file per finished episode.

Layout under `root`: `episode_<index:06d>.npz` (the per-frame arrays, keyed by feature name, each
`(T, *shape)`) and `episode_<index:06d>.json` (its `EpisodeMeta` plus frame count and keys). Each file
is written to a temporary name, flushed to disk, then `os.replace`d; the JSON sidecar goes last, so an
episode is finished exactly when both exist. A crash leaves at worst a `*.tmp` file or an `.npz`
without sidecar: `done_indices()` ignores them and `clean_partial()` removes them.

Worker processes may `put` different indices into one store concurrently. Call `clean_partial()`
once before the workers start, never while they run (it would remove their in-flight files).

An episode that must not reach a dataset (its physics went unstable, a frame holds NaN or an
impossible value) is `reject`ed instead: `episode_<index:06d>.rejected.json` records why. It is
never a finished episode, so a rerun collects it again, and the marker goes once it is put.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from pipeline.artifacts import json_default
from pipeline.data.schema import DatasetSchema, Source
from pipeline.errors import DatasetError

STORE_FORMAT = 1
# zlib level of the staged .npz files. numpy's savez_compressed uses 6; 1 writes a teleop session (three
# cameras, 267 frames) in 0.8 s instead of 1.9, 37 % larger. Staging is a resumable cache, not a DVC output:
# the datasets written from it are the same either way, and np.load reads both.
NPZ_ZLIB_LEVEL = 1
_NAME = re.compile(r"^episode_(\d{6,})\.(npz|json)$")
_REJECTED = re.compile(r"^episode_(\d{6,})\.rejected\.json$")


@dataclass(frozen=True)
class EpisodeMeta:
    """What the dataset card and `meta/dexcopilot_episodes.jsonl` record about one episode.

    index: the episode's index in the collection plan (the dataset keeps staged episodes in this
    order); source: a `Source` label (`controller`, `teleop`, ...); task: the language instruction
    stored on every frame; success: the episode's headline success (e.g. the grasp held);
    signals: every success signal by name (`SuccessSignals.as_dict()`); params: the controller or
    operator parameters that produced the episode; seed: the env reset seed; events: where control
    of the arm changed hands (an operator's takeover from a policy, a hand-back), by frame; health:
    the episode's physics warnings and rejected commands.
    """

    index: int
    source: str
    task: str
    object_name: str
    seed: int
    success: bool
    signals: dict[str, bool | float] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)  # control changes: {"frame", "t_s", "event"}
    health: dict[str, Any] = field(default_factory=dict)  # physics health and rejected commands (sim/health.py)

    @property
    def invalid_reason(self) -> str:
        """Why this episode must stay out of every dataset ("" when it may go in): unstable physics."""
        return str(self.health.get("reason", "")) if self.health.get("unstable") else ""

    def __post_init__(self) -> None:
        if not isinstance(self.index, int) or self.index < 0:
            raise DatasetError(f"episode index must be an int >= 0, got {self.index!r}")
        object.__setattr__(self, "source", Source.parse(self.source).label)
        object.__setattr__(self, "success", bool(self.success))
        if not self.task:
            raise DatasetError(f"episode {self.index}: task must be a non-empty instruction")

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, raw: Mapping[str, Any], where: str) -> EpisodeMeta:
        names = set(cls.__dataclass_fields__)
        try:
            return cls(**{k: v for k, v in raw.items() if k in names})
        except TypeError as e:
            raise DatasetError(f"{where}: episode metadata is incomplete ({e})") from None


@dataclass(frozen=True)
class Episode:
    """A finished episode: metadata and arrays `(T, *shape)` keyed by feature name."""

    meta: EpisodeMeta
    frames: dict[str, np.ndarray]

    @property
    def n_frames(self) -> int:
        return next(iter(self.frames.values())).shape[0]


class EpisodeStore:
    """Finished episodes of one collection run, staged on disk until the dataset is written.

    schema: when given, `put` checks every episode's frames against it (keys, dtypes, shapes) so a
    bad episode fails in the worker that made it, not hours later in the writer.
    """

    def __init__(self, root: str | Path, schema: DatasetSchema | None = None) -> None:
        self.root = Path(root)
        self.schema = schema
        self.root.mkdir(parents=True, exist_ok=True)

    def __repr__(self) -> str:
        return f"EpisodeStore({str(self.root)!r}, {len(self.done_indices())} episodes)"

    def _path(self, index: int, ext: str) -> Path:
        return self.root / f"episode_{index:06d}.{ext}"

    # ------------------------------------------------------------ writing

    def put(self, meta: EpisodeMeta, frames: Mapping[str, np.ndarray], overwrite: bool = False) -> Path:
        """Stage one finished episode atomically; return its `.npz` path.

        frames: feature key -> `(T, *shape)` array, T >= 1 and the same for every key (no `task`:
        it comes from `meta.task`). Raises DatasetError if the episode is already staged (unless
        `overwrite`), or if frames do not fit the store's schema.
        """
        where = f"{self.root}: episode {meta.index}"
        if not overwrite and meta.index in self:
            raise DatasetError(f"{where} is already staged; skip it (see done_indices()) or pass overwrite=True")
        if self.schema is not None:
            arrays = self.schema.check_frames(frames, where)
        else:
            arrays = {k: np.asarray(v) for k, v in frames.items()}
            lengths = {k: (a.shape[0] if a.ndim else 0) for k, a in arrays.items()}
            if not arrays or len(set(lengths.values())) != 1 or 0 in lengths.values():
                raise DatasetError(f"{where}: frames need one or more keys, all with the same T >= 1, got {lengths}")
        if "task" in arrays:
            raise DatasetError(f"{where}: pass the task in EpisodeMeta.task, not as a frame array")
        sidecar = {
            "store_format": STORE_FORMAT,
            **meta.to_json(),
            "n_frames": int(next(iter(arrays.values())).shape[0]),
            "keys": sorted(arrays),
        }
        text = json.dumps(sidecar, indent=1, sort_keys=True, default=json_default).encode()  # fails before any write
        if overwrite:  # never leave a new array file paired with an old sidecar
            self._path(meta.index, "json").unlink(missing_ok=True)
        npz = self._path(meta.index, "npz")
        _atomic_write(npz, lambda f: write_npz(f, arrays))
        _atomic_write(self._path(meta.index, "json"), lambda f: f.write(text))
        self._rejected_path(meta.index).unlink(missing_ok=True)
        return npz

    def reject(self, meta: EpisodeMeta, kind: str, reason: str) -> Path:
        """Record that episode `meta.index` ran but must not be staged (`kind`: "sim_unstable" or
        "invalid_frame"; `reason` says why); whatever was staged for it goes. It stays out of
        `done_indices()`, so a rerun collects it again."""
        self.remove(meta.index)
        path = self._rejected_path(meta.index)
        record = {"store_format": STORE_FORMAT, **meta.to_json(), "kind": kind, "reason": reason}
        _atomic_write(path, lambda f: f.write(json.dumps(record, indent=1, sort_keys=True, default=json_default).encode()))
        return path

    def rejected(self) -> dict[int, dict[str, Any]]:
        """Rejected episodes by index: their metadata, `kind` and `reason`."""
        out = {}
        for p in sorted(self.root.iterdir()):
            if (m := _REJECTED.match(p.name)) is not None:
                out[int(m[1])] = json.loads(p.read_text())
        return out

    def verify(self, index: int) -> str:
        """"" when episode `index`'s arrays file is whole (its zip directory reads); else why not.
        Cheap: it reads the directory at the end of the file, not the arrays."""
        path = self._path(index, "npz")
        try:
            with zipfile.ZipFile(path) as z:
                names = z.namelist()
        except (OSError, zipfile.BadZipFile, EOFError) as e:
            return f"{path}: unreadable ({type(e).__name__}: {e})"
        keys = sorted(n.removesuffix(".npy") for n in names)
        if keys != sorted(self._sidecar(index)["keys"]):
            return f"{path}: holds {keys}, its sidecar lists {sorted(self._sidecar(index)['keys'])}"
        return ""

    def _rejected_path(self, index: int) -> Path:
        return self.root / f"episode_{index:06d}.rejected.json"

    def unreject(self, index: int) -> None:
        self._rejected_path(index).unlink(missing_ok=True)

    def remove(self, index: int) -> bool:
        """Unstage episode `index` (e.g. its spec changed); return whether it was staged. Sidecar first,
        so a crash in between leaves a partial episode, never a finished one with missing arrays."""
        was_done = index in self
        self._path(index, "json").unlink(missing_ok=True)
        self._path(index, "npz").unlink(missing_ok=True)
        return was_done

    def clean_partial(self) -> list[Path]:
        """Remove what a crash leaves: temporary files, and an episode's arrays or sidecar without the
        other. Return the removed paths. Not while workers write (their in-flight files look partial)."""
        removed = []
        for p in sorted(self.root.iterdir()):
            m = _NAME.match(p.name)
            pair = p.with_suffix(".json" if m is not None and m[2] == "npz" else ".npz")
            if p.is_file() and (p.name.endswith(".tmp") or (m is not None and not pair.exists())):
                p.unlink()
                removed.append(p)
        return removed

    # ------------------------------------------------------------ reading

    def done_indices(self) -> list[int]:
        """Indices of finished episodes (sidecar and arrays both present), ascending."""
        done = []
        for p in self.root.iterdir():
            m = _NAME.match(p.name)
            if m is not None and m[2] == "json" and p.with_suffix(".npz").is_file():
                done.append(int(m[1]))
        return sorted(done)

    def __len__(self) -> int:
        return len(self.done_indices())

    def __contains__(self, index: int) -> bool:
        return self._path(index, "json").is_file() and self._path(index, "npz").is_file()

    def meta(self, index: int) -> EpisodeMeta:
        """The metadata of a finished episode (cheap: reads only the sidecar)."""
        return EpisodeMeta.from_json(self._sidecar(index), f"{self._path(index, 'json')}")

    def n_frames(self, index: int) -> int:
        return int(self._sidecar(index)["n_frames"])

    def load(self, index: int) -> Episode:
        """Metadata and all arrays of a finished episode."""
        if index not in self:
            raise DatasetError(f"{self.root}: episode {index} is not staged; finished episodes: {self.done_indices()}")
        path = self._path(index, "npz")
        try:
            with np.load(path, allow_pickle=False) as z:
                frames = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
            raise DatasetError(
                f"{path}: cannot read staged episode {index} ({e}); delete it and collect it again"
            ) from None
        return Episode(self.meta(index), frames)

    def __iter__(self) -> Iterator[Episode]:
        """Finished episodes in index order, loaded one at a time."""
        for i in self.done_indices():
            yield self.load(i)

    def _sidecar(self, index: int) -> dict[str, Any]:
        path = self._path(index, "json")
        try:
            raw = json.loads(path.read_text())
        except FileNotFoundError:
            raise DatasetError(f"{self.root}: episode {index} is not staged (no {path.name})") from None
        except json.JSONDecodeError as e:
            raise DatasetError(
                f"{path}: corrupt episode sidecar ({e}); delete it and collect episode {index} again"
            ) from None
        if raw.get("store_format") != STORE_FORMAT:
            raise DatasetError(f"{path}: store format {raw.get('store_format')!r}, this code reads {STORE_FORMAT}")
        return raw


def write_npz(f: IO[bytes], arrays: Mapping[str, np.ndarray], level: int = NPZ_ZLIB_LEVEL) -> None:
    """`np.savez_compressed(f, **arrays)` at zlib `level` (numpy's file layout: one `<key>.npy` member per
    array, fixed member dates, so equal arrays give equal bytes; at level 6 the bytes equal numpy's)."""
    with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=level, allowZip64=True) as zf:
        for key, value in arrays.items():
            with zf.open(f"{key}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


def _atomic_write(path: Path, write: Callable[[IO[bytes]], object]) -> None:
    """Write `path` through a temporary file in the same directory, fsync, then `os.replace`."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)  # make the rename itself durable
    finally:
        os.close(dir_fd)
