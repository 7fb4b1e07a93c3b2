"""ros2_ws builds with colcon, and the nodes are installed where ``ros2 run`` looks:
``<install>/<pkg>/lib/<pkg>/<executable>`` (ament_python's setup.cfg script_dir)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
COLCON = shutil.which("colcon") or str(Path(sys.executable).with_name("colcon"))

EXECUTABLES = {
    "ei_sim": ["sim_node", "recorder_node", "robot_container", "ei-forage"],
    "ei_coordination": ["robot_node"],
}


@pytest.mark.skipif(not Path(COLCON).exists(), reason="colcon is not installed")
def test_colcon_build_installs_the_nodes(tmp_path):
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    out = subprocess.run(
        [COLCON, "--log-base", str(tmp_path / "log"), "build",
         "--base-paths", str(ROOT / "ros2_ws" / "src"),
         "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "4 packages finished" in out.stdout
    install = tmp_path / "install"
    for pkg, names in EXECUTABLES.items():
        for name in names:
            exe = install / pkg / "lib" / pkg / name
            assert exe.is_file() and os.access(exe, os.X_OK), exe
        assert (install / pkg / "share" / pkg / "package.xml").is_file()
        assert (install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file()
    for pkg in ("ei_msgs_py", "ei_ros"):  # the packages without executables
        assert (install / pkg / "share" / pkg / "package.xml").is_file()
    # the installed entry points run (here: the container's --help, no ROS graph needed)
    site = sorted(install.glob("*/lib/python3*/site-packages"))
    run_env = dict(env, PYTHONPATH=os.pathsep.join(map(str, site)))
    h = subprocess.run([str(install / "ei_sim" / "lib" / "ei_sim" / "robot_container"), "--help"],
                       env=run_env, capture_output=True, text=True, timeout=60)
    assert h.returncode == 0 and "--ids" in h.stdout, h.stderr
    # the build left nothing in the source tree
    assert not list((ROOT / "src").glob("*/*.egg-info"))
