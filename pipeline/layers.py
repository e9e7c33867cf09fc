"""The layer map: which package sits on which layer. Each module imports only from its own layer and
below, and packages of one layer never import each other in a cycle (tests/test_layers.py walks
the import graph). A registry may name a higher layer's factory as a "module:attr" string: that is
where a higher layer plugs in, not an import (the DVC-deps test still counts it).
`python -m pipeline.layers` writes the table into docs/architecture.md.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

# layer -> (units, what the layer is for). A unit is a package or a module; a module belongs to the
# unit that is the longest dotted prefix of its name.
LAYERS: dict[int, tuple[tuple[str, ...], str]] = {
    0: (
        ("pipeline", "pipeline.errors", "pipeline.seeding", "pipeline.config", "pipeline.params", "pipeline.profiles",
         "pipeline.paths", "pipeline.artifacts", "pipeline.parallel", "pipeline.codegraph", "pipeline.layers", "pipeline.dvcfile",
         "pipeline.data.schema", "pipeline.teleop.messages"),
        "the vocabulary everyone shares: errors, seeding, params, artifact paths, the dataset feature schema, "
        "the operator-input messages",
    ),  # fmt: skip
    1: (("pipeline.sim", "pipeline.crosssim"), "the MuJoCo world: arm, hands, tactile, cameras, objects, scenes, the env; its PyBullet twin"),
    2: (("pipeline.control",), "IK, force-adaptive controller, grasp planner, trajectories, the HandPolicy / ArmPolicy slots"),
    3: (
        ("pipeline.operators", "pipeline.teleop", "pipeline.sessionlog", "pipeline.data", "pipeline.policies"),
        "simulated operators, the teleop stack (arm slot, copilot), session logs, datasets, policies: side by side",
    ),
    4: (("pipeline.rollout",), "run any arm slot x hand slot in the env, in parallel workers"),
    5: (("pipeline.eval", "pipeline.reports"), "protocols and statistics; tables and figures"),
    6: (
        ("stages", "benchmarks", "pipeline.flows", "pipeline.teleop.live", "pipeline.teleop.client", "pipeline.sim.views"),
        "entry points: DVC stages, benchmarks, flows, command-line tools",
    ),
}
DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"
BEGIN, END = "<!-- layers:begin (python -m pipeline.layers) -->", "<!-- layers:end -->"


def unit_of(module: str) -> str:
    """The layer-map unit a module belongs to; KeyError for a module the map does not place."""
    best = max((u for us, _ in LAYERS.values() for u in us if module == u or module.startswith(u + ".")), key=len, default=None)
    if best is None:
        raise KeyError(f"module {module!r} is on no layer; add it (or its package) to pipeline/layers.py")
    return best


def layer_of(module: str) -> int:
    unit = unit_of(module)
    return next(layer for layer, (units, _) in LAYERS.items() if unit in units)


def table() -> str:
    """The layer map as a markdown table, top layer first."""
    rows = ["| layer | packages and modules | what it is for |", "|---|---|---|"]
    for layer in sorted(LAYERS, reverse=True):
        units, why = LAYERS[layer]
        rows.append(f"| {layer} | {', '.join(f'`{u}`' for u in units)} | {why} |")
    return "\n".join(rows)


def render(doc: str) -> str:
    """`doc` with the text between the layer markers replaced by the current table."""
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    if not pattern.search(doc):
        raise ValueError(f"{DOC}: no {BEGIN} ... {END} block to write the layer table into")
    return pattern.sub(lambda _: f"{BEGIN}\n{table()}\n{END}", doc)


if __name__ == "__main__":
    DOC.write_text(render(DOC.read_text()))
    print(f"wrote the layer table into {DOC}", file=sys.stderr)
