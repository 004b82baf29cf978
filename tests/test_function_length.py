"""No function in dynresp_py is over 80 lines unless its docstring says why it must be one piece
(the words "one piece" in its docstring, with the reason)."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "dynresp_py"
MAX_LINES = 80
# Files whose long functions are being restructured separately: listed by the test below, not failed.
PENDING: set[str] = set()


def long_functions() -> list[tuple[str, str, int, int]]:
    out = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).as_posix()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_LINES and "one piece" not in (ast.get_docstring(node) or ""):
                    out.append((rel, node.name, node.lineno, n))
    return out


def test_no_function_over_80_lines() -> None:
    found = long_functions()
    bad = [f"dynresp_py/{rel}:{line}: {name} is {n} lines" for rel, name, line, n in found if rel not in PENDING]
    assert not bad, "split these into named steps (or say in the docstring why each is one piece):\n" + \
        "\n".join(bad)
    # the pending ones are known (the list shrinks; a new long function there fails too)
    pending = {(rel, name) for rel, name, _, _ in found if rel in PENDING}
    assert not pending, pending
