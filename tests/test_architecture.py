"""The package's structure: layers as folders, no upward import, no import cycle, and the
interfaces its parts declare.

The import graph is built from the source (every ``import`` and ``from ... import`` of a
bridgesim module, those inside functions included: a deferred import hides a cycle from
the interpreter, not from the reader), and sorted topologically (graphlib), which fails on
a cycle and names it. Each module belongs to a layer (:data:`LAYERS`, lowest first: a
subpackage, or a top-level module by name) and imports only from its own layer and the
layers below; docs/architecture.md, "Layers", is the same list in prose.
"""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "bridgesim"

#: the layers, lowest first: each a name and the subpackages or top-level modules in it
LAYERS = (
    ("foundation", {"parameters", "mechanisms", "cache", "numba_cache", "compiled", "seeds", "_version", "provenance"}),
    ("bridge", {"bridge"}),
    ("vehicles", {"vehicles"}),
    ("scenario", {"config"}),
    ("traffic", {"traffic"}),
    ("solver", {"solver"}),
    ("results", {"results"}),
    ("analysis", {"analysis"}),
    ("studies", {"studies"}),
    ("interface", {"cli"}),
)


def _imported(module: str, tree: ast.AST, modules: set) -> set:
    """The bridgesim modules that ``module`` (a dotted name below bridgesim) imports."""
    package = module.rsplit(".", 1)[0] if "." in module else ""
    found = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)] if package else []
                prefix = ".".join([*base, node.module] if node.module else base)
            elif node.module and (node.module == "bridgesim" or node.module.startswith("bridgesim.")):
                prefix = node.module.removeprefix("bridgesim").lstrip(".")
            else:
                continue
            names = [prefix] + [f"{prefix}.{a.name}" if prefix else a.name for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name.removeprefix("bridgesim.") for a in node.names if a.name.startswith("bridgesim.")]
        found.update(n for n in names if n in modules and n != module)
    return found


def import_graph() -> dict:
    """Module -> the bridgesim modules it imports (dotted names below bridgesim)."""
    paths = {
        ".".join(p.relative_to(PACKAGE).with_suffix("").parts).removesuffix(".__init__"): p
        for p in PACKAGE.rglob("*.py")
    }
    paths.pop("__init__", None)  # the package's front door imports lazily by name (bridgesim._API)
    modules = set(paths)
    return {m: _imported(m, ast.parse(p.read_text()), modules) for m, p in paths.items()}


def layer_of(module: str, layers=LAYERS) -> int:
    """The rank of a module's layer in ``layers`` (0 the lowest)."""
    top = module.split(".")[0]
    for rank, (_, members) in enumerate(layers):
        if top in members:
            return rank
    raise LookupError(f"bridgesim.{module} is in no layer: add it to LAYERS and to docs/architecture.md")


def upward_imports(graph: dict, layers=LAYERS) -> list[str]:
    """Every import of a module from a layer above its own, as 'a (layer) imports b (layer)'."""
    found = []
    for module, imported in sorted(graph.items()):
        for other in sorted(imported):
            if layer_of(other, layers) > layer_of(module, layers):
                found.append(
                    f"{module} ({layers[layer_of(module, layers)][0]}) imports "
                    f"{other} ({layers[layer_of(other, layers)][0]})"
                )
    return found


def test_every_module_sits_in_a_layer_folder():
    graph = import_graph()
    for module in graph:
        layer_of(module)  # names the module that is in no layer
    folders = {p.parent.name for p in PACKAGE.glob("*/*.py")}
    assert all((PACKAGE / name / "__init__.py").is_file() for name in folders)  # no namespace packages
    assert folders == {"bridge", "vehicles", "traffic", "solver", "results", "analysis", "studies"}
    top_level = sorted(m for m in graph if "." not in m and m not in folders)
    assert len(top_level) <= 10, f"modules beside the layer folders: {top_level}"


def test_no_module_imports_from_a_layer_above_its_own():
    assert upward_imports(import_graph()) == []


def test_the_layer_check_finds_an_upward_import():
    graph = {"bridge.aero": {"solver.kernel"}, "solver.kernel": {"bridge.aero"}, "cli": {"studies.study"}}
    assert upward_imports(graph) == ["bridge.aero (bridge) imports solver.kernel (solver)"]
    with pytest.raises(LookupError, match="bridgesim.plotting is in no layer"):
        layer_of("plotting")


def test_the_import_graph_has_no_cycle():
    graph = import_graph()
    assert len(graph) > 30 and graph["studies.study"] >= {"studies.realisation", "results.tables"}  # the graph is read
    try:
        order = list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as err:
        pytest.fail(f"import cycle: {' imports '.join(reversed(err.args[1]))}")
    assert set(order) == set(graph)


def test_the_cycle_test_finds_a_cycle():
    """The check itself: a graph with a deferred import back is refused."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}}
    with pytest.raises(graphlib.CycleError):
        list(graphlib.TopologicalSorter(graph).static_order())
    tree = ast.parse("def f():\n    from .a import x\n")
    assert _imported("c", tree, {"a", "b", "c"}) == {"a"}  # an import inside a function counts


def test_both_structural_models_satisfy_the_declared_interface():
    from bridgesim.bridge import greatbelt, structure, suspension

    assert set(structure.MODELS.values()) == {greatbelt, suspension}
    for name, model in structure.MODELS.items():
        assert isinstance(model, structure.StructuralModel), name
        par = greatbelt.DeckCableParameters(structure=name, elements_per_span=(4, 8, 4))
        system = model.assemble_field("vertical", par, 1e11)
        assert isinstance(system, structure.FieldSystem), name
        assert system.K.shape == system.M.shape == (system.free.size, system.free.size)
    with pytest.raises(ValueError, match="structure 'truss': use one of"):
        structure.model_of("truss")
