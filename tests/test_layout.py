"""The tree is the architecture: no import cycle between the project's modules (counting
the imports inside functions too), and only ``ros/`` subpackages import rclpy."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"ei_msgs_py", "ei_ros", "ei_coordination", "ei_sim", "ei_foraging"}
#: packages that are shells through and through (ROS plumbing: no core to keep rclpy out of)
SHELL_PACKAGES = {"ei_ros"}


def modules() -> dict[str, Path]:
    found = {}
    for top in PACKAGES:
        base = ROOT / "src" / top
        for path in (base / top).rglob("*.py"):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def imports(path: Path, names: set[str]) -> set[str]:
    """The project modules ``path`` imports anywhere in it (``from pkg import mod`` counts
    ``pkg.mod`` when that is a module, else ``pkg``)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in PACKAGES:
            subs = [f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in names]
            out.update(subs or [node.module])
    return out


def graph() -> dict[str, set[str]]:
    mods = modules()
    names = set(mods)
    return {m: imports(p, names) - {m} for m, p in mods.items()}


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(g.get(m, ())):
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state and (c := visit(n)):
                return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(g):
        if m not in state and (c := visit(m)):
            return c
    return None


def test_no_import_cycle():
    # a package's __init__ importing its own modules is how a package re-exports, not a cycle
    g = {m: {n for n in deps if not n.startswith(m + ".")} for m, deps in graph().items()}
    assert find_cycle(g) is None, " -> ".join(find_cycle(g))


def test_the_cycle_finder_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def _imports_rclpy(nodes) -> bool:
    return any(isinstance(n, ast.Import) and any(a.name.split(".")[0] == "rclpy" for a in n.names)
               or isinstance(n, ast.ImportFrom) and (n.module or "").split(".")[0] == "rclpy"
               for n in nodes)


def test_only_ros_subpackages_import_rclpy():
    """At module level only ``ros/`` imports rclpy; inside a function also the interface
    package (``ei_msgs_py.qos.to_rclpy``, a codec that serializes with rclpy) and the ROS
    plumbing (``ei_ros``), so that importing anything outside ``ros/`` never loads it."""
    for name, path in modules().items():
        tree = ast.parse(path.read_text())
        in_ros = ".ros." in f".{name}."
        if name.split(".")[0] in SHELL_PACKAGES:
            assert not _imports_rclpy(tree.body), f"{name} imports rclpy at module level"
            continue
        if _imports_rclpy(tree.body):
            assert in_ros, f"{name} imports rclpy at module level"
        if _imports_rclpy(ast.walk(tree)):
            assert in_ros or name.startswith("ei_msgs_py."), f"{name} imports rclpy"


def test_pyproject_lists_every_subpackage():
    """A plain (non-editable) ``pip install .`` ships only the packages pyproject.toml names:
    a subpackage missing there would import in the editable checkout and fail installed."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    on_disk = {name for name, path in modules().items() if path.name == "__init__.py"}
    # data directories are listed as packages too (their files are package data)
    data = {name for name in listed - on_disk
            if (ROOT / "src" / name.split(".")[0] / name.replace(".", "/")).is_dir()}
    assert listed - data == on_disk and data == {"ei_sim.presets", "ei_sim.live.web",
                                                  "ei_coordination.data"}
