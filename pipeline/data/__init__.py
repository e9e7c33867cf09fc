"""Datasets: LeRobot feature schemas, the resumable episode staging store, the writer and validation.

- schema.py         the feature vocabulary of every dataset, versioned (layer 0: everyone may read it)
- frames.py         an env observation -> the features of one recorded frame (recording and policies)
- episodes.py       EpisodeStore: one atomically written file per finished episode (resumable collection)
- lerobot_writer.py staged episodes -> a LeRobot v3 dataset with its card and per-episode metadata
- validate.py       the check every dataset passes before its stage finishes
- publish.py        write + validate, built beside the old dataset and moved into place when it passes
- derive.py         a dataset plus features computed from its columns (videos linked), validated, moved into place
- mcap_convert.py   a session log (MCAP) -> the 30 Hz frames of the arm_hand schema

Typical stage: `schema = hand_demos_schema_for(hand_spec("xhand"))`; workers `EpisodeStore(dir,
schema).put(EpisodeMeta(...), frames)` for every index not in `done_indices()`; then
`publish_dataset(store, paths, schema, card_info=...)` (its summary goes into the stage's metrics).
"""
