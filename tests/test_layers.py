"""Layers (pipeline/layers.py): no module imports from a layer above its own, no cycle between the
packages of one layer, every module is on a layer, and docs/architecture.md shows the current map.
Registry strings ("module:factory") are not imports: they are how a higher layer plugs in."""

from pipeline import codegraph, layers


def violations(modules: list[str]) -> list[str]:
    """Every upward import, and every cycle between units of one layer, each naming the import lines."""
    found, edges = [], {}
    for m in modules:
        for imp in (i for i in codegraph.imports_of(m) if not i.by_name):
            a, b = layers.unit_of(m), layers.unit_of(imp.module)
            if layers.layer_of(imp.module) > layers.layer_of(m):
                found.append(f"{m}:{imp.line} imports {imp.module} (layer {layers.layer_of(m)} -> {layers.layer_of(imp.module)})")
            elif a != b and layers.layer_of(a) == layers.layer_of(b) and not b.startswith(a + "."):
                edges.setdefault(a, {}).setdefault(b, f"{m}:{imp.line} imports {imp.module}")

    def path(start: str, goal: str, seen: set[str]) -> list[str] | None:
        for b, where in edges.get(start, {}).items():
            if b == goal:
                return [where]
            if b not in seen and (rest := path(b, goal, seen | {b})) is not None:
                return [where, *rest]
        return None

    for a in sorted(edges):
        if (cycle := path(a, a, {a})) is not None:
            found.append(f"cycle {a} -> {a}: " + "; ".join(cycle))
    return found


def test_no_upward_or_cyclic_imports():
    assert violations(codegraph.all_modules()) == []


def test_it_fails_on_an_upward_import_and_a_cycle(monkeypatch):
    real = codegraph.imports_of
    extra = {"pipeline.sim.env": codegraph.Import(7, "pipeline.rollout.hand_demo", False),
             "pipeline.sessionlog.reader": codegraph.Import(9, "pipeline.data.mcap_convert", False)}  # fmt: skip
    monkeypatch.setattr(codegraph, "imports_of", lambda m: real(m) + ((extra[m],) if m in extra else ()))
    found = violations(codegraph.all_modules())
    assert "pipeline.sim.env:7 imports pipeline.rollout.hand_demo (layer 1 -> 4)" in found
    assert any(v.startswith("cycle pipeline.data -> pipeline.data") and "pipeline.sessionlog.reader:9" in v for v in found)


def test_architecture_doc_shows_the_layer_map():
    assert layers.DOC.read_text() == layers.render(layers.DOC.read_text()), "run: python -m pipeline.layers"
