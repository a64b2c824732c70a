"""The package layout as docs/architecture.md draws it, checked on the source: one-way layers,
no import cycle (imports inside functions included), modules and functions short enough to
read."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "wheelset_model"

#: Stages of the data flow, lowest first; a module may import its own stage and lower ones.
#: Top-level modules (errors, units, ...) are the base every stage may use.
LAYERS = ["axle", "material", "rail", "stepping", "fmu", "analysis", "vehicle",
          ("report", "plotting"), "cli"]


def _modules() -> dict[str, Path]:
    out = {}
    for p in PKG.rglob("*.py"):
        parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _resolve(mod: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(mod: str, path: Path) -> set[str]:
    """Every wheelset_model module that ``mod`` imports, anywhere in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(mod, path.name == "__init__.py", node)
            names = [target] + [f"{target}.{a.name}" for a in node.names]
        else:
            continue
        for n in names:
            while n and n not in MODULES:
                n = n.rpartition(".")[0]
            if n and n.startswith("wheelset_model") and n != mod:
                found.add(n)
    return found


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def _layer(mod: str) -> int | None:
    parts = mod.split(".")
    if len(parts) < 3 and not (len(parts) == 2 and (PKG / parts[1]).is_dir()):
        return None  # top-level module: the base
    for i, layer in enumerate(LAYERS):
        if parts[1] in (layer if isinstance(layer, tuple) else (layer,)):
            return i
    return None


def test_every_stage_is_a_subpackage_and_known():
    subpackages = {p.name for p in PKG.iterdir() if (p / "__init__.py").exists()}
    known = {n for layer in LAYERS for n in (layer if isinstance(layer, tuple) else (layer,))}
    assert subpackages - {"data"} == known


#: The package root re-exports the public names and ``python -m wheelset_model`` runs the CLI:
#: facades above every stage.
FACADES = {"wheelset_model", "wheelset_model.__main__"}


def test_layers_point_one_way():
    wrong = []
    for mod, deps in GRAPH.items():
        if mod in FACADES:
            continue
        lm = _layer(mod)
        for dep in deps:
            ld = _layer(dep)
            if ld is not None and (lm is None or ld > lm):
                wrong.append(f"{mod} -> {dep}")
    assert wrong == []


def test_no_import_cycle():
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in GRAPH:
        if v not in index:
            visit(v)
    # a package __init__ that re-exports its modules is not a cycle with them
    cycles = [c for c in cycles if not all(_is_reexport(a, b) for a in c for b in c if a != b)]
    assert cycles == []


def _is_reexport(a: str, b: str) -> bool:
    return b.startswith(a + ".") or a.startswith(b + ".")


@pytest.mark.parametrize("mod", sorted(MODULES))
def test_modules_and_functions_are_short(mod):
    path = MODULES[mod]
    text = path.read_text(encoding="utf-8")
    assert text.count("\n") <= 400, f"{mod}: {text.count(chr(10))} lines"
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            assert n <= 80, f"{mod}.{node.name}: {n} lines"


def test_cli_command_groups_use_the_library_only():
    """cli/: one module per command group; they share ``cli.common``, nothing else of cli/
    (``cli.main`` assembles them)."""
    shared = {"wheelset_model.cli", "wheelset_model.cli.common"}
    for mod, deps in GRAPH.items():
        if mod.startswith("wheelset_model.cli.") and mod not in shared | {"wheelset_model.cli.main"}:
            assert {d for d in deps if d.startswith("wheelset_model.cli")} <= shared, mod
