"""`datasets.Features` built in linear time: the same object, without upstream's quadratic constructor.

Every LeRobot dataset open reads `meta/episodes/*.parquet` through Hugging Face `datasets`, which
builds `Features` objects for its ~150-200 columns (a project dataset's per-episode statistics) many
times over (from the arrow schema, on copies, on every `Dataset`). `Features.__init__` (datasets 4.x)
re-assigns each column through `__setitem__`, and `__setitem__` is wrapped by
`keep_features_dicts_synced`, which recomputes `require_decoding` over *all* columns after each
assignment: quadratic in the columns. Measured in bench_policy's smoke run: 20 metadata opens, 15.2 s
of its 50 s, 12.4 s of it in 580 `Features.__init__` calls (6.6 M `require_decoding` calls).

`linear_init` does what upstream's `__init__` does (the pre-4.0 `[feature]` -> `List(feature)`
conversion, column by column) with plain dict assignment, and computes the decoding table once at
the end: the same dict, the same values, the same `_column_requires_decoding`
(`tests/data/test_hf_features.py` compares them on the project's dataset schemas and on nested and
old-style features). `linear_features()` puts it in place for a block, or for a function as a
decorator (`@linear_features()`); `datasets` is imported only when the block starts.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


def _check_old_list(feature):
    """datasets < 4 wrote a list feature as `[feature]`: upstream converts it to `List(feature)`, nested too."""
    from datasets.features import features as hf

    if isinstance(feature, list):
        return hf.List(hf._visit(feature[0], _check_old_list))
    return feature


def linear_init(*args, **kwargs) -> None:
    """`Features.__init__` without re-deriving the decoding table after every column."""
    if not args:
        raise TypeError("descriptor '__init__' of 'Features' object needs an argument")
    from datasets.features import features as hf

    self, *args = args
    dict.__init__(self, *args, **kwargs)
    for column_name, feature in self.items():  # same keys, so iterating while assigning is safe (as upstream)
        dict.__setitem__(self, column_name, hf._visit(feature, _check_old_list))
    self._column_requires_decoding = {col: hf.require_decoding(feature) for col, feature in self.items()}


@contextlib.contextmanager
def linear_features() -> Iterator[None]:
    """Build every `datasets.Features` in this block with `linear_init` (nests; restores on exit)."""
    from datasets.features import features as hf

    original = hf.Features.__init__
    hf.Features.__init__ = linear_init
    try:
        yield
    finally:
        hf.Features.__init__ = original
