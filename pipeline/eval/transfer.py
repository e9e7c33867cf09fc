"""Transfer statistics of cross-simulator runs (pipeline/eval/crosssim.py): per policy, success in each
simulator with Wilson 95 % intervals, McNemar's exact test on the paired trials, the transfer ratio
(other simulator's success / the reference's) with a percentile bootstrap over objects (objects
resampled with replacement, all trials of an object kept together), and the difference of two
policies' ratios with a paired bootstrap. Rows: dicts with `policy`, `simulator`, `object`, `trial`,
`success`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pipeline.eval.stats import paired_comparison, rate_summary
from pipeline.seeding import rng

BOOTSTRAP_SAMPLES = 2000
REFERENCE = "mujoco"


def paired_by_object(rows: Sequence[Mapping[str, Any]], policy: str, reference: str, other: str) -> dict[str, list[tuple[bool, bool]]]:
    """`policy`'s trials as object -> [(success in `reference`, success in `other`)], each trial paired by
    (object, trial). Raises when a trial ran in only one simulator or twice in one."""
    runs: dict[str, dict[tuple[str, int], bool]] = {reference: {}, other: {}}
    for r in rows:
        if r["policy"] != policy or r["simulator"] not in runs:
            continue
        key = (str(r["object"]), int(r["trial"]))
        if key in runs[r["simulator"]]:
            raise ValueError(f"policy {policy!r}: trial {key} appears twice in {r['simulator']}")
        runs[r["simulator"]][key] = bool(r["success"])
    unpaired = sorted(set(runs[reference]) ^ set(runs[other]))
    if unpaired:
        raise ValueError(f"policy {policy!r}: trials not run in both {reference} and {other}: {unpaired[:5]}{' ...' if len(unpaired) > 5 else ''}")
    if not runs[reference]:
        raise ValueError(f"policy {policy!r}: no trials in {reference} and {other}")
    out: dict[str, list[tuple[bool, bool]]] = {}
    for key in sorted(runs[reference]):
        out.setdefault(key[0], []).append((runs[reference][key], runs[other][key]))
    return out


def _check_bootstrap(samples: int, level: float) -> None:
    if samples < 1 or not 0 < level < 1:
        raise ValueError(f"need samples >= 1 and 0 < level < 1, got samples={samples}, level={level}")


def _success_counts(by_object: Mapping[str, Sequence[tuple[bool, bool]]], names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Per object, in `names` order: successes in the reference simulator and in the other."""
    ref = np.array([sum(a for a, _ in by_object[n]) for n in names], dtype=float)
    oth = np.array([sum(b for _, b in by_object[n]) for n in names], dtype=float)
    return ref, oth


def _resampled_ratios(ref: np.ndarray, oth: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Other / reference successes of each resample (a row of object indices); NaN where the reference has none."""
    ref_b, oth_b = ref[idx].sum(axis=1), oth[idx].sum(axis=1)
    return np.divide(oth_b, ref_b, out=np.full(len(idx), np.nan), where=ref_b > 0)


def transfer_ratio(by_object: Mapping[str, Sequence[tuple[bool, bool]]], r: np.random.Generator, samples: int = BOOTSTRAP_SAMPLES,
                   level: float = 0.95) -> dict[str, Any]:  # fmt: skip
    """Other / reference success rate, and its percentile bootstrap interval over objects (objects drawn
    with replacement, each with all its trials). Undefined (None) where the reference has no success; the
    interval is over the resamples where it has some, and `undefined_resamples` counts the others."""
    _check_bootstrap(samples, level)
    ref, oth = _success_counts(by_object, list(by_object))
    ratio = float(oth.sum() / ref.sum()) if ref.sum() > 0 else None
    ratios = _resampled_ratios(ref, oth, r.integers(0, len(ref), size=(samples, len(ref))))
    ok = np.isfinite(ratios)
    lo = hi = None
    if ok.any():
        lo, hi = np.quantile(ratios[ok], [(1 - level) / 2, (1 + level) / 2])
        lo, hi = round(float(lo), 4), round(float(hi), 4)
    return {"ratio": None if ratio is None else round(ratio, 4), "ci_low": lo, "ci_high": hi, "level": level,
            "bootstrap_samples": samples, "undefined_resamples": int((~ok).sum()), "objects": len(ref)}  # fmt: skip


def ratio_difference(a: Mapping[str, Sequence[tuple[bool, bool]]], b: Mapping[str, Sequence[tuple[bool, bool]]], r: np.random.Generator,
                     samples: int = BOOTSTRAP_SAMPLES, level: float = 0.95) -> dict[str, Any]:  # fmt: skip
    """Policy b's transfer ratio minus policy a's on the same objects, with a paired percentile bootstrap
    (one draw of objects serves both ratios). Resamples where either reference has no success are left out."""
    _check_bootstrap(samples, level)
    if sorted(a) != sorted(b):
        raise ValueError(f"the two policies ran on different objects: {sorted(set(a) ^ set(b))[:5]}")
    names = sorted(a)
    counts = [_success_counts(d, names) for d in (a, b)]
    idx = r.integers(0, len(names), size=(samples, len(names)))
    diff = _resampled_ratios(*counts[1], idx) - _resampled_ratios(*counts[0], idx)
    ok = np.isfinite(diff)
    point = [oth.sum() / ref.sum() if ref.sum() > 0 else np.nan for ref, oth in counts]
    lo, hi = np.quantile(diff[ok], [(1 - level) / 2, (1 + level) / 2]) if ok.any() else (np.nan, np.nan)
    rnd = lambda v: None if not np.isfinite(v) else round(float(v), 4)  # noqa: E731
    return {"difference": rnd(point[1] - point[0]), "ci_low": rnd(lo), "ci_high": rnd(hi), "level": level,
            "bootstrap_samples": samples, "undefined_resamples": int((~ok).sum())}  # fmt: skip


def tactile_comparisons(rows: Sequence[Mapping[str, Any]], pairs: Sequence[tuple[str, str]], other: str, seed: int,
                        samples: int = BOOTSTRAP_SAMPLES, reference: str = REFERENCE) -> list[dict[str, Any]]:  # fmt: skip
    """For each (a, b) of policies that both ran in `other`: b's transfer ratio minus a's (ratio_difference),
    the bootstrap drawn from `rng(seed, "crosssim_eval", "difference", a, b, other)`."""
    ran = {(r["policy"], r["simulator"]) for r in rows}
    out = []
    for a, b in pairs:
        if (a, other) in ran and (b, other) in ran:
            d = ratio_difference(paired_by_object(rows, a, reference, other), paired_by_object(rows, b, reference, other),
                                 rng(seed, "crosssim_eval", "difference", a, b, other), samples)  # fmt: skip
            out.append({"first": a, "second": b, "simulator": other} | d)
    return out


def summarise(rows: Sequence[Mapping[str, Any]], seed: int, samples: int = BOOTSTRAP_SAMPLES, reference: str = REFERENCE) -> dict[str, Any]:
    """Per policy: success in each simulator it ran in (Wilson 95 %) and, per other simulator, McNemar on
    the paired trials and the transfer ratio. Bootstraps draw from `rng(seed, "crosssim_eval", "bootstrap",
    policy, simulator)`."""
    out: dict[str, Any] = {}
    for policy in dict.fromkeys(r["policy"] for r in rows):
        ran = list(dict.fromkeys(r["simulator"] for r in rows if r["policy"] == policy))
        if reference not in ran:
            raise ValueError(f"policy {policy!r} has no {reference} runs to compare with")
        entry: dict[str, Any] = {"success": {}, "transfer": {}}
        for other in (s for s in ran if s != reference):
            by_object = paired_by_object(rows, policy, reference, other)
            pairs = [p for v in by_object.values() for p in v]
            first = {i: a for i, (a, _) in enumerate(pairs)}
            second = {i: b for i, (_, b) in enumerate(pairs)}
            mc = paired_comparison(first, second)
            entry["success"].setdefault(reference, rate_summary(sum(first.values()), len(pairs)))
            entry["success"][other] = rate_summary(sum(second.values()), len(pairs))
            entry["transfer"][other] = transfer_ratio(by_object, rng(seed, "crosssim_eval", "bootstrap", policy, other), samples) | {
                "mcnemar": {"pairs": mc["pairs"], f"only_{reference}": mc["only_first"], f"only_{other}": mc["only_second"],
                            "p_value": round(float(mc["p_value"]), 6)},
            }  # fmt: skip
        out[policy] = entry
    return out


def row_key(row: Mapping[str, Any]) -> tuple[str, str, str, int]:
    """A run's trial: (policy, protocol, split, trial index), as in hand_vla_eval's rows."""
    return row["policy"], row["protocol"], row["split"], row["trial"]


def reproduced(rows: Sequence[Mapping[str, Any]], reference_rows: Sequence[Mapping[str, Any]], simulator: str = REFERENCE) -> dict[str, Any]:
    """How many of the `simulator` runs in `rows` equal, field for field, the row `reference_rows`
    (another evaluation's, e.g. hand_vla_eval's) record for the same trial; `differ` names the others
    and the fields that differ."""
    theirs = {row_key(r): r for r in reference_rows}
    ours = [r for r in rows if r["simulator"] == simulator and row_key(r) in theirs]
    differ = [{"trial": list(row_key(r)), "fields": sorted(k for k, v in theirs[row_key(r)].items() if r.get(k) != v)} for r in ours]
    differ = [d for d in differ if d["fields"]]
    return {"compared": len(ours), "identical": len(ours) - len(differ), "differ": differ}
