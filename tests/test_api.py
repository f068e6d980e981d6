"""The public API: every exported name resolves, and hexrun stays light."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from pathlib import Path

import hexrun


def test_every_exported_name_resolves() -> None:
    assert hexrun.__all__, "hexrun must declare its public names"
    for name in hexrun.__all__:
        assert getattr(hexrun, name) is not None, name


def test_hexrun_import_pulls_in_no_workstation_packages() -> None:
    code = (
        "import sys, hexrun\n"
        "from hexrun import build_robot, load_config\n"
        "bad = [m for m in ('typer', 'mujoco', 'pinocchio', 'matplotlib', 'hexcache', 'hexsim',"
        " 'numba', 'dask', 'distributed')"
        " if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


# What hexrun may import (pyproject's core dependencies are exactly the third-party ones here).
CORE = {"numpy", "h5py", "ompl"}
LAZY = {
    "numba",  # a compiled kernel, when installed
    "rclpy", "builtin_interfaces", "diagnostic_msgs", "geometry_msgs", "rcl_interfaces",
    "sensor_msgs", "std_msgs", "trajectory_msgs",  # the ROS 2 node's (hexrun.ros.node), from
    # ROS 2 itself (extra ros2; rcl_interfaces comes with rclpy: the parameter descriptors)
    "rosbags",  # hexrun.ros.types' type stores, when asked for (extra ros)
}


def _imports(tree: ast.Module) -> Iterator[tuple[str, bool, int]]:
    """(top-level package, imported at module level, line) of every absolute import."""
    top = {id(node) for node in tree.body}
    top |= {id(n) for node in tree.body if isinstance(node, ast.If | ast.Try)
            for n in ast.walk(node)}  # guarded imports at module level run at import time
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        for name in names:
            yield name.split(".")[0], id(node) in top, node.lineno


def test_hexrun_imports_only_its_core_dependencies() -> None:
    root = Path(hexrun.__file__).resolve().parent
    bad = []
    for path in sorted(root.rglob("*.py")):
        for name, at_top, line in _imports(ast.parse(path.read_text(encoding="utf-8"))):
            if name in sys.stdlib_module_names or name == "hexrun" or name in CORE:
                continue
            if name in LAZY and not at_top:
                continue
            where = "at import time" if at_top else "lazily"
            bad.append(f"{path.relative_to(root.parent)}:{line}: {name} ({where})")
    assert not bad, "hexrun imports beyond numpy, h5py, ompl:\n" + "\n".join(bad)


def test_the_core_dependencies_are_what_hexrun_imports() -> None:
    meta = tomllib.loads((Path(hexrun.__file__).resolve().parents[1] / "pyproject.toml")
                         .read_text(encoding="utf-8"))
    names = {re.split(r"[<>=!~\[ ;]", d, maxsplit=1)[0].lower()
             for d in meta["project"]["dependencies"]}
    assert names == CORE


def test_the_console_script_names_the_extra_when_typer_is_missing() -> None:
    """On a robot computer with hexrun alone (no typer): one line, exit 1, no traceback."""
    code = ("import sys; sys.modules['typer'] = None\n"
            "from hexcache.entry import main\nmain()\n")
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                          text=True, check=False, env={**os.environ, "PYTHONPATH": str(root)})
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [
        'hexcache: the command line needs typer, which is not installed: pip install '
        '"hexstab[cli]"'], done.stderr
