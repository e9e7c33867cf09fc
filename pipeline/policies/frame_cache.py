"""Decode every camera frame of a LeRobot dataset once per dataset version into memory-mapped uint8 arrays.

LeRobot decodes video per sample (seek to a keyframe, decode forward, per camera, every epoch):
about 170 ms a sample for three cameras here, 40x the model's compute. The cache holds, per camera,
`(total_frames, H, W, 3)` uint8 rows in the dataset's absolute frame order, decoded with the same
decoder (PyAV, rgb24) and the same nearest-timestamp rule as LeRobot's reader, so a cached frame
equals `LeRobotDataset(...)[i][key] * 255` exactly.

Layout: `<cache_dir>/<dataset name>-<fingerprint[:16]>/<camera key>.u8` (raw rows) and
`<camera key>.json` (written last: shape, fingerprint). The fingerprint hashes every file under the
dataset's `meta/`, `data/` and `videos/`, so a rewritten dataset gets a new cache folder and the old
one is never read. The default cache dir is `$DEXCOPILOT_CACHE_DIR/frames`, else `~/.cache/dexcopilot/frames`.
"""

from __future__ import annotations

import hashlib
import json
import mmap
import os
import shutil
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from pipeline.data.hf_features import linear_features
from pipeline.data.read import camera_keys
from pipeline.errors import DatasetError

CACHE_FORMAT = 1
FINGERPRINTED_DIRS = ("meta", "data", "videos")


def default_cache_dir() -> Path:
    """`$DEXCOPILOT_CACHE_DIR/frames`, else `~/.cache/dexcopilot/frames`."""
    base = os.environ.get("DEXCOPILOT_CACHE_DIR")
    return (Path(base) if base else Path.home() / ".cache" / "dexcopilot") / "frames"


def dataset_fingerprint(root: str | Path) -> str:
    """sha256 over the relative path and bytes of every file under `meta/`, `data/` and `videos/` of `root`."""
    root = Path(root)
    digest = hashlib.sha256(f"dexcopilot frame cache v{CACHE_FORMAT}".encode())
    files = sorted(p for d in FINGERPRINTED_DIRS for p in (root / d).rglob("*") if p.is_file())
    if not files:
        raise DatasetError(f"{root}: no LeRobot dataset files under {'/, '.join(FINGERPRINTED_DIRS)}/")
    for path in files:
        digest.update(str(path.relative_to(root)).encode() + b"\0")
        with path.open("rb") as f:
            for block in iter(lambda: f.read(1 << 22), b""):
                digest.update(block)
    return digest.hexdigest()


def decode_video(path: Path) -> Iterator[tuple[float, np.ndarray]]:
    """(timestamp s, (H, W, 3) uint8 rgb24) for every frame of a video, in presentation order (LeRobot's decode)."""
    import av

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        for frame in container.decode(stream):
            if frame.pts is not None:
                yield float(frame.pts * stream.time_base), frame.to_ndarray(format="rgb24")


@dataclass(frozen=True)
class FrameCache:
    """Memory-mapped frames of one dataset version: `frames(key)` is (total_frames, H, W, 3) uint8, read-only."""

    folder: Path
    fingerprint: str
    arrays: dict[str, np.ndarray]
    decoded: int  # frames decoded to build this cache in this call (0 when it was reused)

    def frames(self, key: str) -> np.ndarray:
        if key not in self.arrays:
            raise DatasetError(f"frame cache {self.folder} has no camera {key!r}; it has {sorted(self.arrays)}")
        return self.arrays[key]

    @classmethod
    @linear_features()
    def open(
        cls,
        root: str | Path,
        keys: Sequence[str] | None = None,
        cache_dir: str | Path | None = None,
        progress: bool = True,
    ) -> FrameCache:
        """The cache of the LeRobot dataset at `root` for camera `keys` (default: all), building what is missing."""
        root = Path(root)
        cameras = camera_keys(root)
        keys = list(cameras if keys is None else keys)
        for key in keys:
            if key not in cameras:
                raise DatasetError(f"{root}: {key!r} is not a camera of this dataset (cameras: {cameras})")
        fingerprint = dataset_fingerprint(root)
        folder = Path(cache_dir or default_cache_dir()) / f"{root.name}-{fingerprint[:16]}"
        folder.mkdir(parents=True, exist_ok=True)
        arrays, decoded, dataset = {}, 0, None
        for key in keys:
            if _read_manifest(folder, key, fingerprint) is None:
                if dataset is None:  # every episode, whatever split the caller trains on
                    from lerobot.datasets.lerobot_dataset import LeRobotDataset

                    dataset = LeRobotDataset(f"local/{root.name}", root=root, video_backend="pyav")
                decoded += _build(dataset, key, folder, fingerprint, progress)
            shape = tuple(_read_manifest(folder, key, fingerprint)["shape"])  # type: ignore[index]
            arrays[key] = _map(folder / f"{key}.u8", shape)
        return cls(folder, fingerprint, arrays, decoded)


def _map(path: Path, shape: tuple[int, ...]) -> np.ndarray:
    """Read-only memory map of `path` as uint8 `shape`, read ahead into the page cache when it fits in RAM.

    Training reads frames in random order; from a cold page cache each one is a page fault (about 2x
    slower a step on a 2 GB cache here), while the kernel's read-ahead streams the file in a second or two.
    """
    with path.open("rb") as f:
        mapped = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    if hasattr(mmap, "MADV_WILLNEED") and mapped.size() < os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 4:
        mapped.madvise(mmap.MADV_WILLNEED)
    return np.frombuffer(mapped, dtype=np.uint8).reshape(shape)


def _read_manifest(folder: Path, key: str, fingerprint: str) -> dict | None:
    path = folder / f"{key}.json"
    if not path.is_file():
        return None
    manifest = json.loads(path.read_text())
    ok = manifest.get("format") == CACHE_FORMAT and manifest.get("fingerprint") == fingerprint
    return manifest if ok and (folder / f"{key}.u8").is_file() else None


def _build(dataset: object, key: str, folder: Path, fingerprint: str, progress: bool) -> int:
    """Decode camera `key` of every frame into `folder/<key>.u8`; return the number of frames decoded."""
    from tqdm.auto import tqdm

    meta = dataset.meta  # type: ignore[attr-defined]
    root = Path(dataset.root)  # type: ignore[attr-defined]
    total = int(meta.total_frames)
    h, w, c = (int(s) for s in meta.features[key]["shape"])
    tmp = folder / f".{key}.u8.{os.getpid()}.partial"
    rows = np.memmap(tmp, dtype=np.uint8, mode="w+", shape=(total, h, w, c))
    filled = np.zeros(total, dtype=bool)
    decoded = 0
    bar = tqdm(total=total, desc=f"frame cache {key.rsplit('.', 1)[-1]}", unit="frame", disable=not progress)
    try:
        if meta.features[key]["dtype"] == "video":
            for path, queries in _video_queries(dataset, key).items():
                decoded += _fill_from_video(root / path, queries, rows, filled, float(dataset.tolerance_s), bar)  # type: ignore[attr-defined]
        else:  # images stored in the parquet files: decode each row's PNG once
            table = dataset.hf_dataset.select_columns([key, "index"])  # type: ignore[attr-defined]
            for start in range(0, len(table), 256):
                part = table[start : start + 256]
                for image, index in zip(part[key], part["index"], strict=True):
                    rows[int(index)] = (image * 255).round().to(torch.uint8).permute(1, 2, 0).numpy()
                    filled[int(index)] = True
                    decoded += 1
                bar.update(len(part["index"]))
        if not filled.all():
            missing = np.flatnonzero(~filled)
            raise DatasetError(f"{root}: frame cache for {key!r} got no frame for {len(missing)} rows (first {missing[:5].tolist()})")
        rows.flush()
        del rows
        os.replace(tmp, folder / f"{key}.u8")
        manifest = {"format": CACHE_FORMAT, "fingerprint": fingerprint, "key": key, "shape": [total, h, w, c], "dataset": str(root)}
        (folder / f".{key}.json.tmp").write_text(json.dumps(manifest, indent=2) + "\n")
        os.replace(folder / f".{key}.json.tmp", folder / f"{key}.json")
    finally:
        bar.close()
        if tmp.exists():
            tmp.unlink()
    return decoded


def _video_queries(dataset: object, key: str) -> dict[str, list[tuple[float, int]]]:
    """Per video file: (timestamp in the file, absolute frame index) of every frame, sorted by time."""
    meta = dataset.meta  # type: ignore[attr-defined]
    table = dataset.hf_dataset.data  # type: ignore[attr-defined]
    index = np.asarray(table.column("index").to_numpy(), dtype=np.int64)
    episode = np.asarray(table.column("episode_index").to_numpy(), dtype=np.int64)
    timestamp = np.asarray(table.column("timestamp").to_numpy(), dtype=np.float64)
    queries: dict[str, list[tuple[float, int]]] = {}
    for ep in np.unique(episode):
        row = meta.episodes[int(ep)]
        path = str(meta.get_video_file_path(int(ep), key))
        start = float(row[f"videos/{key}/from_timestamp"])
        mine = episode == ep
        queries.setdefault(path, []).extend(zip((start + timestamp[mine]).tolist(), index[mine].tolist(), strict=True))
    return {p: sorted(q) for p, q in queries.items()}


def _fill_from_video(
    path: Path, queries: list[tuple[float, int]], rows: np.memmap, filled: np.ndarray, tolerance_s: float, bar: object
) -> int:
    """Stream the video once; give each query the decoded frame nearest in time (LeRobot's rule)."""
    j, decoded, previous = 0, 0, None
    for ts, image in decode_video(path):
        decoded += 1
        while j < len(queries) and queries[j][0] <= ts:
            q, idx = queries[j]
            best = previous if previous is not None and q - previous[0] <= ts - q else (ts, image)
            _put(best, q, idx, rows, filled, tolerance_s, path)
            bar.update(1)  # type: ignore[attr-defined]
            j += 1
        if j == len(queries):
            break
        previous = (ts, image)
    for q, idx in queries[j:]:  # past the last frame
        if previous is None:
            raise DatasetError(f"{path}: no frame decoded")
        _put(previous, q, idx, rows, filled, tolerance_s, path)
        bar.update(1)  # type: ignore[attr-defined]
    return decoded


def _put(frame: tuple[float, np.ndarray], query: float, idx: int, rows: np.memmap, filled: np.ndarray, tol: float, path: Path) -> None:
    if abs(frame[0] - query) >= tol:
        raise DatasetError(
            f"{path}: the nearest frame to t={query:.4f} s is at {frame[0]:.4f} s, beyond LeRobot's tolerance {tol} s"
        )
    rows[idx] = frame[1]
    filled[idx] = True


def clear(cache_dir: str | Path | None = None) -> None:
    """Remove every cached frame under `cache_dir` (default: the default cache dir)."""
    shutil.rmtree(Path(cache_dir or default_cache_dir()), ignore_errors=True)
