"""No function in ``src/`` is longer than a reader can hold: 100 lines at most, from its
``def`` line to its last line (docstring and comments included), methods and nested
functions each counted on their own (docs/architecture.md, "Extending")."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
LIMIT = 100


def long_functions(root: Path = SRC, limit: int = LIMIT) -> list[str]:
    """``path:line name (N lines)`` of every function under ``root`` longer than ``limit``."""
    out = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > limit:
                    out.append(f"{path.relative_to(root.parent)}:{node.lineno} {node.name} "
                               f"({lines} lines)")
    return out


def test_no_function_in_src_is_over_100_lines():
    assert SRC.is_dir()
    assert long_functions() == []


def test_the_check_sees_a_long_function_and_a_long_method(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(LIMIT))
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "m.py").write_text(
        f"def short():\n    return 1\n\n\ndef long():\n{body}\n\n\n"
        f"class C:\n    def method(self):\n{body.replace('    ', '        ')}\n")
    found = long_functions(tmp_path)
    assert [f.split()[1] for f in found] == ["long", "method"]
    assert found[0] == f"{tmp_path.name}/pkg/m.py:5 long ({LIMIT + 1} lines)"
