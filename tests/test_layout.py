"""The tree is the architecture: no import cycle between the project's modules (counting
the imports inside functions, and the modules a module imports by name through importlib,
e.g. ``cli/main.py``'s table of subcommands), none between its subpackages (the live view
and the ROS shells, say), and only the shells (``ros/`` subpackages and the ``ei_ros``
package) import rclpy."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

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


def _imports_by_name(tree: ast.AST) -> bool:
    """Whether the module calls ``importlib.import_module`` or ``__import__``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            if isinstance(f, ast.Attribute) and f.attr == "import_module" or \
                    isinstance(f, ast.Name) and f.id in ("import_module", "__import__"):
                return True
    return False


def _docstrings(tree: ast.AST) -> set[int]:
    return {id(node.body[0].value) for node in ast.walk(tree)
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
            and node.body and isinstance(node.body[0], ast.Expr)
            and isinstance(node.body[0].value, ast.Constant)}


def importlib_strings(tree: ast.AST, names: set[str]) -> set[str]:
    """The project modules a module imports by name: in a module that imports through
    importlib, every string (docstrings aside) that is the dotted name of a project
    module below a package's top (``"ei_sim.cli.sim"``; a bare ``"ei_sim"`` is more often
    a node or logger name than an import)."""
    if not _imports_by_name(tree):
        return set()
    skip = _docstrings(tree)
    return {node.value for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and id(node) not in skip and "." in node.value and node.value in names}


def _is_type_checking(node: ast.AST) -> bool:
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
            and node.test.id == "TYPE_CHECKING")


def imports(path: Path, names: set[str]) -> set[str]:
    """The project modules ``path`` imports anywhere in it (``from pkg import mod`` counts
    ``pkg.mod`` when that is a module, else ``pkg``), importlib strings included."""
    out = set()
    tree = ast.parse(path.read_text())
    guarded = {id(n) for g in ast.walk(tree) if _is_type_checking(g) for b in g.body
               for n in ast.walk(b)}  # `if TYPE_CHECKING:` imports: annotations, not run
    for node in ast.walk(tree):
        if id(node) in guarded:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in PACKAGES:
            subs = [f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in names]
            out.update(subs or [node.module])
    return out | importlib_strings(tree, names)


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


def module_graph() -> dict[str, set[str]]:
    # a package's __init__ importing its own modules is how a package re-exports, not a cycle
    return {m: {n for n in deps if not n.startswith(m + ".")} for m, deps in graph().items()}


def test_no_import_cycle():
    """Among the modules, importlib strings included."""
    g = module_graph()
    assert find_cycle(g) is None, " -> ".join(find_cycle(g))


def layer(module: str) -> str:
    """A module's subpackage (``ei_sim.ros.replay`` -> ``ei_sim.ros``); a package's own
    modules stand for themselves (``ei_sim.hosts``, ``ei_coordination.fsm``)."""
    parts = module.split(".")
    return ".".join(parts[:2])


def layer_graph(of) -> dict[str, set[str]]:
    g: dict[str, set[str]] = {}
    for m, deps in module_graph().items():
        g.setdefault(of(m), set()).update(of(d) for d in deps if of(d) != of(m))
    return g


def test_no_cycle_between_packages():
    """The packages import downwards: ei_msgs_py and ei_ros, then ei_coordination, then
    ei_sim, then ei_foraging (the API)."""
    g = layer_graph(lambda m: m.split(".")[0])
    assert find_cycle(g) is None, " -> ".join(find_cycle(g))


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_no_cycle_between_subpackages(package):
    """Within a package, between its subpackages and modules (``ei_sim.live`` and
    ``ei_sim.ros``, ``ei_sim.cli`` and the rest): each imports only downwards, never back."""
    g = {k: {d for d in v if d.split(".")[0] == package}
         for k, v in layer_graph(layer).items() if k.split(".")[0] == package}
    assert find_cycle(g) is None, " -> ".join(find_cycle(g))


def test_importlib_strings_are_followed():
    """The subcommands ``cli/main.py`` names in its table are edges of the graph, and the
    subcommand modules do not import ``cli.main`` back."""
    g = graph()
    assert {"ei_sim.cli.sim", "ei_sim.cli.replay", "ei_sim.cli.game"} <= g["ei_sim.cli.main"]
    assert not [m for m, deps in g.items() if "ei_sim.cli.main" in deps]


def test_the_cycle_finder_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
    names = {"p.a", "p.b"}
    tree = ast.parse('"""p.a"""\nimport importlib\nT = {"x": "p.b"}\nimportlib.import_module(T["x"])')
    assert importlib_strings(tree, names) == {"p.b"}  # the docstring's name is no import
    assert importlib_strings(ast.parse('T = "p.b"'), names) == set()  # no importlib: a name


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
