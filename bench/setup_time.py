"""How long the README's two set-up commands take on a fresh clone, and what the tests report.

Run: ``python bench/setup_time.py [--out FOLDER] [--only K] [--pip-cache]``. Clones the
repository's committed HEAD into a scratch folder, reads the two commands from the README's
set-up block (the one source), runs each there exactly as written (with ``bash``), and
writes ``setup.json``: each command's wall time, the test summary of command 2 (passed,
skipped, deselected, and the reasons for the skips), the commit and the machine. pip gets an
empty download cache unless ``--pip-cache``, so the times are a new machine's. ``--only K``
runs command K and keeps the other command's row of an earlier ``setup.json`` in ``--out``.
``bench/doc_figures.py`` puts these figures into the README.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from _common import OUT, REPO, OutOption, bench_app, machine, write_json

app = bench_app(__doc__)

_COUNTS = re.compile(r"(\d+) (passed|failed|skipped|deselected|errors?|xfailed|xpassed)")


def setup_commands(readme: Path) -> list[str]:
    """The README's set-up commands: the non-comment lines of the first ```bash block after
    the "Set-up" heading."""
    text = readme.read_text(encoding="utf-8")
    at = text.index("## Set-up")
    block = text[text.index("```bash", at) + len("```bash"):]
    block = block[:block.index("```")]
    return [ln.strip() for ln in block.splitlines() if ln.strip() and not ln.startswith("#")]


def test_summary(output: str) -> dict[str, Any]:
    """pytest's final counts and its ``SKIPPED`` reasons (with ``-ra``, as configured)."""
    last = [ln for ln in output.splitlines() if " in " in ln and _COUNTS.search(ln)]
    counts = {k: int(n) for n, k in _COUNTS.findall(last[-1])} if last else {}
    skips = [ln for ln in output.splitlines() if ln.startswith("SKIPPED")]
    return {"counts": counts, "skip_reasons": skips}


@app.command()
def main(out: OutOption = OUT,
         only: Annotated[int, typer.Option("--only", help="Run only command 1 or 2 "
                                            "(0: both).", min=0, max=2)] = 0,
         empty_cache: Annotated[bool, typer.Option(
             "--empty-pip-cache/--pip-cache",
             help="Give pip an empty download cache, as on a new machine.")] = True) -> None:
    commands = setup_commands(REPO / "README.md")
    if len(commands) != 2:
        raise typer.BadParameter(f"expected two set-up commands in README.md, found "
                                 f"{len(commands)}")
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], check=True,
                            capture_output=True, text=True).stdout.strip()
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        clone = Path(scratch) / "hexstab"
        subprocess.run(["git", "clone", "--quiet", "--no-hardlinks", str(REPO), str(clone)],
                       check=True)
        env = {k: v for k, v in os.environ.items()
               if k not in ("VIRTUAL_ENV", "PYTHONPATH", "HEXSTAB_DASK_SCHEDULER")}
        if empty_cache:
            (Path(scratch) / "pip-cache").mkdir()
            env["PIP_CACHE_DIR"] = str(Path(scratch) / "pip-cache")
        for k, command in enumerate(commands, 1):
            if only and k != only:
                continue
            t0 = time.perf_counter()
            done = subprocess.run(["bash", "-c", command], cwd=clone, env=env, check=False,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            wall = time.perf_counter() - t0
            row = {"command": k, "text": command, "wall_s": wall, "exit": done.returncode,
                   "empty_pip_cache": empty_cache, "tail": done.stdout.splitlines()[-5:]}
            if "pytest" in command:
                row["tests"] = test_summary(done.stdout)
            rows.append(row)
            typer.echo(f"command {k}: {wall / 60:.1f} min, exit {done.returncode}")
    previous = Path(out) / "setup.json"
    if only and previous.is_file():  # keep the other command's row from an earlier run
        with contextlib.suppress(ValueError, KeyError, TypeError):
            kept = json.loads(previous.read_text(encoding="utf-8"))["commands"]
            rows = sorted([r for r in kept if r["command"] != only] + rows,
                          key=lambda r: r["command"])
    path = write_json(out, "setup.json", {"machine": machine(), "commit": commit,
                                          "commands": rows})
    typer.echo(f"-> {path}")


if __name__ == "__main__":
    app()
