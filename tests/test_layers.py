"""The import structure of dynresp_py: no module imports a higher layer, and no import circle.

Data flows one way: deck text -> cards -> model -> solvers -> result -> io/plots, with the study
and the command line on top. The layers, lowest first (a module may import its own package and
any lower layer, never a higher one nor another package of its own layer):

0. ``errors``: the exception family;
1. ``fileio`` (atomic HDF5 writes, digests), ``overrides`` (``--set`` text) and ``heap`` (the C heap's
   trim threshold): small helpers;
2. ``deck``: deck text to typed cards (the card declarations);
3. ``aero`` (aerodynamic models), ``nonlinear`` (element kinds and the compiled graph kernels) and
   ``importers`` (Nastran, ZAERO and OUTPUT4 files to deck text, on the deck parser);
4. ``model`` (cards to the assembled model) and ``result`` (the run result type);
5. ``solvers``: IOM march, flutter, diagnostics;
6. ``io``: result files and figures;
7. ``dynresp_py`` itself (the Python API of ``__init__``: load_deck, run, flutter, save);
8. ``study``: parametric studies and regression suites (on the Python API);
9. ``cli``: the ``dynresp`` commands; 10. ``__main__`` (``python -m dynresp_py``).

Two exceptions: ``from .. import __version__`` (the root package defines it before importing
anything else), and ``Result.save`` calling ``io.hdf5.write_result`` (a method the results
contract names, ``res.save("fin.h5")``; the import is made inside the method, and nothing else
in the result layer reaches io). Imports inside functions count (they are the same dependency, made later). The
flutter core (``solvers/flutter`` except ``deck_entry``) imports neither ``deck`` nor ``model``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "dynresp_py"
LAYERS = {
    "errors": 0, "fileio": 1, "overrides": 1, "heap": 1, "deck": 2, "aero": 3, "nonlinear": 3, "importers": 3,
    "model": 4, "result": 4,
    "solvers": 5, "io": 6, "": 7, "study": 8, "cli": 9, "__main__": 10,
}


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def is_package(mod: str) -> bool:
    return (PKG.parent / mod.replace(".", "/") / "__init__.py").exists()


def exists(mod: str) -> bool:
    p = PKG.parent / mod.replace(".", "/")
    return p.with_suffix(".py").exists() or (p / "__init__.py").exists()


def imports_of(path: Path) -> list[tuple[str, int]]:
    """The dynresp_py modules imported by ``path`` (every import statement, at any depth)."""
    mod = module_name(path)
    pkg = mod if is_package(mod) else mod.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0] == "dynresp_py"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "dynresp_py":
                continue
            if target == "dynresp_py" and [a.name for a in node.names] == ["__version__"]:
                continue
            subs = [f"{target}.{a.name}" for a in node.names if exists(f"{target}.{a.name}")]
            out += [(s, node.lineno) for s in subs] or [(target, node.lineno)]
    return out


def top(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else ""


ALLOWED = {("dynresp_py.result", "dynresp_py.io.hdf5")}   # Result.save (see the module docstring)
MODULES = {module_name(p): p for p in sorted(PKG.rglob("*.py"))}
EDGES = {m: imports_of(p) for m, p in MODULES.items()}


def test_every_top_level_part_has_a_layer() -> None:
    missing = sorted({top(m) for m in MODULES} - set(LAYERS))
    assert not missing, f"give these parts of dynresp_py a layer in this test and its docstring: {missing}"


def test_no_module_imports_a_higher_layer_or_a_sibling_part() -> None:
    bad = []
    for mod, edges in EDGES.items():
        a = top(mod)
        for target, line in edges:
            b = top(target)
            if a == b:
                continue
            if (mod, target) in ALLOWED:
                continue
            if LAYERS[b] >= LAYERS[a]:
                bad.append(f"{MODULES[mod].relative_to(PKG.parent)}:{line}: {mod} (layer {LAYERS[a]}) imports "
                           f"{target} (layer {LAYERS[b]})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_the_flutter_core_reads_no_deck() -> None:
    bad = [f"{mod} imports {t}" for mod, edges in EDGES.items()
           if mod.startswith("dynresp_py.solvers.flutter") and mod.rsplit(".", 1)[-1] not in ("deck_entry", "flutter")
           for t, _ in edges if top(t) in ("deck", "model")]
    assert not bad, bad


def test_no_import_circle() -> None:
    graph = {m: {t for t, _ in e if t in MODULES and t != m and (m, t) not in ALLOWED} for m, e in EDGES.items()}
    # a package's __init__ that re-exports its modules is not a circle with them
    for m in graph:
        graph[m] = {t for t in graph[m] if not (is_package(m) and t.startswith(m + "."))}
    color: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        color[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if color.get(t) == 1:
                cyc = stack[stack.index(t):] + [t]
                pytest.fail("import circle: " + " -> ".join(cyc))
            if t not in color:
                visit(t)
        stack.pop()
        color[m] = 2

    for m in sorted(graph):
        if m not in color:
            visit(m)
