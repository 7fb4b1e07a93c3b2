"""The pure core must import with rclpy blocked (docs/architecture.md: a functional core)."""

import subprocess
import sys

CORE = [
    "ei_msgs_py.records", "ei_msgs_py.bag", "ei_msgs_py.codecs.msgdefs", "ei_msgs_py.bag.errors",
    "ei_coordination.config", "ei_coordination.rng", "ei_coordination.geometry",
    "ei_coordination.fsm", "ei_coordination.detector", "ei_coordination.methods.core",
    "ei_coordination.ei", "ei_coordination.learning", "ei_coordination.selectors",
    "ei_coordination.controller", "ei_coordination.selectors.acim",
    "ei_sim.world.solver", "ei_sim.world.teambots", "ei_sim.world.sensing", "ei_sim.world.runner", "ei_sim.world.summary",
    "ei_sim.world.schedule", "ei_sim.world.models", "ei_coordination.params",
    "ei_coordination.selectors.registry", "ei_sim.experiments.game.matrix",
    "ei_coordination.plugins", "ei_coordination.methods.registry", "ei_coordination.methods.dispatch",
    "ei_sim.world.grid", "ei_sim.world.homes", "ei_sim.hosts",
]


def test_core_imports_without_rclpy():
    code = ("import sys\nsys.modules['rclpy'] = None\n"
            "for name in ('std_msgs', 'geometry_msgs', 'rosgraph_msgs', 'visualization_msgs'):\n"
            "    sys.modules[name] = None\n"
            f"import importlib\nfor m in {CORE!r}:\n    importlib.import_module(m)\n"
            "assert sys.modules['rclpy'] is None\nprint('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_core_runs_a_trial_without_rclpy():
    code = ("import sys\nsys.modules['rclpy'] = None\n"
            "from ei_coordination.config import TrialConfig\nfrom ei_sim.world.runner import run_trial\n"
            "r = run_trial(TrialConfig(robots=3, duration_s=5.0), 1)\nprint(r.summary.robots)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "3"
