"""Each package.xml declares what its sources import, and nothing more, under keys rosdep
can resolve: the ROS packages by name, the Python ones by their rosdistro keys (checked
against ros/rosdistro's rosdep/python.yaml, 2026-08-22) or, for those rosdistro does not
list, the project's own rosdep source ``rosdep/ei_foraging.yaml``.  A message package
counts as imported where the sources name one of its types (``pkg/msg/Type``:
``topics.message_class`` imports it by name); what a package needs without importing it
is in :data:`UNIMPORTED`, each with its reason."""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ei_msgs_py", "ei_ros", "ei_coordination", "ei_sim")

# imported top-level module -> the rosdep key that installs it
MODULE_KEYS = {
    "numpy": "python3-numpy", "numba": "python3-numba", "scipy": "python3-scipy",
    "yaml": "python3-yaml", "matplotlib": "python3-matplotlib", "PIL": "python3-pil",
    "tqdm": "python3-tqdm", "pymunk": "python3-pymunk-pip", "mcap": "python3-mcap-pip",
    "mcap_ros2": "mcap-ros2-support", "nashpy": "python3-nashpy-pip",
    "distributed": "python3-dask-distributed-pip", "dask": "python3-dask-distributed-pip",
    "foxglove": "python3-foxglove-sdk-pip",
    "rclpy": "rclpy", "ament_index_python": "rclpy",  # rclpy depends on ament_index_python
    "std_msgs": "std_msgs", "geometry_msgs": "geometry_msgs", "rosgraph_msgs": "rosgraph_msgs",
    "visualization_msgs": "visualization_msgs", "builtin_interfaces": "builtin_interfaces",
}
ROSDISTRO_KEYS = {"python3-numpy", "python3-numba", "python3-scipy", "python3-yaml",
                  "python3-matplotlib", "python3-pil", "python3-tqdm", "mcap-ros2-support",
                  "python3-pytest"}
ROS_PACKAGES = {"rclpy", "std_msgs", "geometry_msgs", "rosgraph_msgs", "visualization_msgs",
                "builtin_interfaces"}
#: what a package needs at run time without an import of its own: key -> why
UNIMPORTED = {
    "ei_msgs_py": {"builtin_interfaces": "codecs/msgdefs.py reads its .msg files (the stamp "
                                         "of std_msgs/Header) for the bags' schemas"},
    "ei_sim": {"python3-pil": "matplotlib's PillowWriter writes report --animate's GIF"},
}
_MESSAGE_TYPE = re.compile(r"^(\w+)/msg/\w+$")


def _top_level_imports(pkg: str) -> set[str]:
    names = set()
    for path in (ROOT / "src" / pkg / pkg).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and (
                    m := _MESSAGE_TYPE.match(node.value)) and m.group(1) in ROS_PACKAGES:
                names.add(m.group(1))  # a message type, imported by name (topics.message_class)
    return names - {pkg}


def imported_modules(pkg: str) -> set[str]:
    """The third-party modules ``pkg`` imports (top-level names)."""
    return {n for n in _top_level_imports(pkg) if n not in sys.stdlib_module_names and n not in PACKAGES}


def imported_packages(pkg: str) -> set[str]:
    """The project's other ROS packages ``pkg`` imports."""
    return _top_level_imports(pkg) & set(PACKAGES)


def depends(pkg: str, tag: str = "exec_depend") -> set[str]:
    root = ET.parse(ROOT / "src" / pkg / "package.xml").getroot()
    return {e.text.strip() for e in root.iter(tag)}


def test_every_imported_module_is_an_exec_depend():
    for pkg in PACKAGES:
        modules = imported_modules(pkg)
        unknown = modules - MODULE_KEYS.keys()
        assert not unknown, f"{pkg} imports {sorted(unknown)}: add them to MODULE_KEYS and package.xml"
        missing = {MODULE_KEYS[m] for m in modules} - depends(pkg)
        assert not missing, f"{pkg}/package.xml lacks {sorted(missing)}"
        assert imported_packages(pkg) <= depends(pkg), f"{pkg}/package.xml lacks a project package"


def test_nothing_is_declared_that_is_not_imported():
    """The other way round: a package declares only what it imports (the robot's package
    does not declare the game analysis's nashpy and matplotlib), or what
    :data:`UNIMPORTED` says it needs without importing it."""
    for pkg in PACKAGES:
        needed = ({MODULE_KEYS[m] for m in imported_modules(pkg)} | imported_packages(pkg)
                  | set(UNIMPORTED.get(pkg, ())))
        extra = depends(pkg) - needed
        assert not extra, f"{pkg}/package.xml declares {sorted(extra)}, which {pkg} does not import"


def test_the_robot_package_imports_no_offline_analysis():
    """The robot is the robot: the game's solver and the plots live in ei_sim."""
    assert not {"nashpy", "matplotlib"} & imported_modules("ei_coordination")


def test_every_key_resolves():
    own = set(yaml.safe_load((ROOT / "rosdep" / "ei_foraging.yaml").read_text()))
    assert not own & ROSDISTRO_KEYS  # the own source only adds what rosdistro lacks
    for pkg in PACKAGES:
        for key in depends(pkg) | depends(pkg, "test_depend"):
            assert key in PACKAGES or key in ROS_PACKAGES or key in ROSDISTRO_KEYS or key in own, \
                f"{pkg}: {key!r} is no rosdep key"


def test_the_own_rosdep_keys_install_the_pinned_pip_packages():
    own = yaml.safe_load((ROOT / "rosdep" / "ei_foraging.yaml").read_text())
    pinned = (ROOT / "pyproject.toml").read_text()
    for key, rules in own.items():
        for os_name in ("debian", "ubuntu"):
            for name in rules[os_name]["pip"]["packages"]:
                assert f'"{name}==' in pinned, (key, name)
