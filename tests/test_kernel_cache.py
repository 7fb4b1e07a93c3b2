"""Numba's kernel cache is keyed on the project's sources, so that editing one module
never leaves another module's compiled kernels running its old code."""

import json
import os
import subprocess
import sys

from ei_coordination import kernel_cache


def test_digest_follows_every_source_byte(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "fsm.py").write_text("X = 1\n")
    (b / "runner.py").write_text("Y = 2\n")
    (a / "notes.txt").write_text("not source")
    first = kernel_cache.source_digest([a, b])
    assert kernel_cache.source_digest([a, b]) == first
    (a / "notes.txt").write_text("changed, but not source")
    assert kernel_cache.source_digest([a, b]) == first
    (b / "runner.py").write_text("Y = 3\n")  # a callee's module changed: a new cache
    assert kernel_cache.source_digest([a, b]) != first


def test_digest_follows_modules_in_subpackages(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "world" / "kernels").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "world" / "kernels" / "contacts.py").write_text("R = 0.1\n")
    first = kernel_cache.source_digest([pkg])
    (pkg / "world" / "kernels" / "contacts.py").write_text("R = 0.2\n")
    assert kernel_cache.source_digest([pkg]) != first
    (pkg / "world" / "kernels" / "contacts.py").write_text("R = 0.1\n")
    assert kernel_cache.source_digest([pkg]) == first
    # a move between subpackages is a change of the key too (a module's path is hashed)
    (pkg / "world" / "kernels" / "contacts.py").rename(pkg / "world" / "contacts.py")
    assert kernel_cache.source_digest([pkg]) != first
    (pkg / "__pycache__").mkdir()
    (pkg / "__pycache__" / "stale.py").write_text("not source")
    moved = kernel_cache.source_digest([pkg])
    (pkg / "__pycache__" / "stale.py").write_text("still not source")
    assert kernel_cache.source_digest([pkg]) == moved


def test_the_cache_is_in_the_users_cache_folder_not_the_package(tmp_path):
    code = ("import json, os, ei_sim, ei_coordination\n"
            "print(json.dumps([os.environ['NUMBA_CACHE_DIR'], os.path.dirname(ei_coordination.__file__)]))")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    cache, package = json.loads(out)
    assert cache.startswith(str(tmp_path / "ei-foraging" / "numba"))
    assert not cache.startswith(package)


def test_kernels_are_cached_under_the_digest_of_all_three_packages():
    code = ("import json, os, ei_sim.world.runner as r, ei_coordination.controller as c\n"
            "from ei_coordination import kernel_cache as k\n"
            "print(json.dumps([os.environ['NUMBA_CACHE_DIR'], r._sense_and_perceive._cache._cache_path,"
            " c._perceive._cache._cache_path, [str(d) for d in k.package_dirs()],"
            " k.source_digest(k.package_dirs())]))")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    root, runner_path, controller_path, dirs, digest = json.loads(out)
    assert os.path.basename(root) == digest
    assert runner_path.startswith(root) and controller_path.startswith(root)
    assert sorted(os.path.basename(d) for d in dirs) == ["ei_coordination", "ei_msgs_py", "ei_sim"]


def test_a_cache_dir_the_user_chose_is_kept(tmp_path):
    code = "import os, ei_sim.world.runner; print(os.environ['NUMBA_CACHE_DIR'])"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out.strip() == str(tmp_path)


def test_a_plugin_is_part_of_the_key_also_in_a_child_of_a_keyed_process(tmp_path):
    """A method plugin is compiled into the kernels: naming one in EI_FORAGING_PLUGINS
    (or editing it) is a fresh cache, also in a process that inherits the
    NUMBA_CACHE_DIR its parent's configure() set (its plugins may differ)."""
    code = "import os, ei_coordination; print(os.environ['NUMBA_CACHE_DIR'])"

    def cache_dir(env):
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=120, check=True).stdout.strip()

    plugin = tmp_path / "toy_plugin.py"
    plugin.write_text("X = 1\n")
    base = {k: v for k, v in os.environ.items() if k != "EI_FORAGING_PLUGINS"}
    plain = cache_dir(base)
    with_plugin = cache_dir({**base, "EI_FORAGING_PLUGINS": str(plugin)})
    assert with_plugin != plain and os.path.dirname(with_plugin) == os.path.dirname(plain)
    plugin.write_text("X = 2\n")
    edited = cache_dir({**base, "EI_FORAGING_PLUGINS": str(plugin)})
    assert edited not in (plain, with_plugin)
    # a child of a keyed process: the inherited directory is recognised as not the user's
    inherited = {**base, "NUMBA_CACHE_DIR": plain, "EI_FORAGING_NUMBA_CACHE_DIR": plain,
                 "EI_FORAGING_PLUGINS": str(plugin)}
    assert cache_dir(inherited) == edited


def test_the_digest_is_kept_under_a_stat_key_not_recomputed_at_each_import(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "fsm.py").write_text("X = 1\n")
    root = tmp_path / "cache"
    root.mkdir()
    digest = kernel_cache.cached_digest(root, [pkg])
    assert digest == kernel_cache.source_digest([pkg], kernel_cache.plugin_files())
    key = root / f"key-{kernel_cache.stat_key([pkg])}.json"
    assert json.loads(key.read_text())["digest"] == digest
    # the kept digest is what the next import reads: nothing is hashed again
    key.write_text(json.dumps({"digest": "kept", "plugins": []}))
    assert kernel_cache.cached_digest(root, [pkg]) == "kept"
    # an edit changes the stat key (size or time): the digest is computed anew
    (pkg / "fsm.py").write_text("X = 22\n")
    assert kernel_cache.cached_digest(root, [pkg]) == kernel_cache.source_digest(
        [pkg], kernel_cache.plugin_files()) != digest
    # a plugin file the record names that changed makes the record stale
    plugin = tmp_path / "p.py"
    plugin.write_text("A = 1\n")
    key = root / f"key-{kernel_cache.stat_key([pkg])}.json"
    key.write_text(json.dumps({"digest": "kept", "plugins": [[str(plugin), 0, 0]]}))
    assert kernel_cache.cached_digest(root, [pkg]) != "kept"
