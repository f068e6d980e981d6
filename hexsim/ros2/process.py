"""hexrun's ROS 2 node as a child process: ``python -m hexrun.ros.node --ros-args
--params-file F.yaml`` on a ROS domain of the caller's, its output in files, stopped by a
signal (SIGINT and SIGTERM exit 0) or killed; and :func:`domain_id`, a domain of the calling
process's own."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
_DOMAINS = itertools.count()


def domain_id() -> int:
    """A ROS domain of this process's own: five per process, chosen by the pid, so that
    parallel runs do not hear each other; in 100..224 (DDS allows 0..232)."""
    return 100 + (os.getpid() % 25) * 5 + next(_DOMAINS) % 5


def parameter_file(params: dict[str, Any], node: str = "hexstab") -> str:
    """A ROS 2 YAML parameter file for ``node``, ``runtime.KEY`` nested as ``runtime:``."""
    lines = [f"{node}:", "  ros__parameters:"]
    nested = {k.removeprefix("runtime."): v for k, v in params.items()
              if k.startswith("runtime.")}
    lines += [f"    {k}: {json.dumps(v)}" for k, v in params.items()
              if not k.startswith("runtime.")]
    if nested:
        lines.append("    runtime:")
        lines += [f"      {k}: {json.dumps(v)}" for k, v in nested.items()]
    return "\n".join(lines) + "\n"


class NodeProcess:
    """hexrun's node started as a process.

    Args:
        folder: where the parameter file (``hexstab.yaml``) and the output go.
        params: the node's parameters (None: ``params_file`` is used as it is, or is
            missing).
        domain: the ROS domain.
        params_file: another parameter file.
        extra: more ROS arguments after the parameter file (``-p name:=value`` ...).
    """

    def __init__(self, folder: Path, params: dict[str, Any] | None, domain: int, *,
                 params_file: Path | None = None, extra: tuple[str, ...] = ()) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.params_file = params_file or folder / "hexstab.yaml"
        if params is not None:
            self.params_file.write_text(parameter_file(params), encoding="utf-8")
        self.out, self.err = folder / "stdout.txt", folder / "stderr.txt"
        env = {**os.environ, "ROS_DOMAIN_ID": str(domain),
               "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
               "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        with self.out.open("wb") as out, self.err.open("wb") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "hexrun.ros.node", "--ros-args", "--params-file",
                 str(self.params_file), *extra], env=env, stdout=out, stderr=err,
                stdin=subprocess.DEVNULL, cwd=ROOT)

    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int, timeout_s: float = 30.0) -> int:
        """Send ``sig`` and wait for the exit code."""
        self.proc.send_signal(sig)
        return self.proc.wait(timeout=timeout_s)

    def kill(self) -> None:
        """Kill it if it still runs."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30.0)

    def stderr(self) -> str:
        return self.err.read_text(encoding="utf-8", errors="replace")

    def output(self) -> str:
        """Everything it printed."""
        return self.out.read_text(encoding="utf-8", errors="replace") + self.stderr()
