"""Benchmark: a digest of the stabiliser's behaviour, to show a refactoring changed nothing.

Run: ``python bench/behaviour_digest.py CONFIG ARTEFACT --out FOLDER [--plain-walk S]`` (then
again on the other code into another folder, and ``--compare A.json B.json``). It runs the
quick closed-loop experiment on every library scenario under every condition with the sensor
streams written as bags, then replays each bag through ``hexcache replay``. The digest hashes
what the code decides: ``runs.csv`` without its wall-time columns, every array of
``traces.npz``, ``plain.csv``, and each replay's ``events.jsonl`` and ``summary.json``
without the fields that measure the host (plan and call times) or name the folder. The
replays plan without a wall-time cap (a copy of the config with ``plan_budget_s = 60``), as
the experiment's work compute model does, so that a loaded host plans as an idle one. Two
digests equal in every entry mean the same bytes.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from _common import CONFIG, ConfigArg, bench_app, write_json

_WALL = ("plan_time", "wall_s", "call_time", "wall", "bag")  # host- and folder-dependent
SCENARIOS = "plate,ice,hole,push,slope"
CONDITIONS = "none,both,pid,both+pid"


def _hexcache() -> list[str]:
    return [str(Path(sys.executable).with_name("hexcache"))]


def _wall(name: str) -> bool:
    return any(w in name for w in _WALL)


def _csv_digest(path: Path) -> str:
    rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8"))))
    keep = [{k: v for k, v in r.items() if not _wall(k)} for r in rows]
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()


def _npz_digest(path: Path) -> str:
    h = hashlib.sha256()
    with np.load(path, allow_pickle=False) as z:
        for name in sorted(z.files):
            a = z[name]
            h.update(name.encode() + str(a.dtype).encode() + str(a.shape).encode())
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _strip(value: object) -> object:
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if not _wall(k)}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _json_lines_digest(path: Path) -> str:
    lines = [_strip(json.loads(x)) for x in path.read_text(encoding="utf-8").splitlines() if x]
    return hashlib.sha256(json.dumps(lines, sort_keys=True).encode()).hexdigest()


def _json_digest(path: Path) -> str:
    data = _strip(json.loads(path.read_text(encoding="utf-8")))
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _uncapped(config: Path, out: Path) -> Path:
    """A copy of ``config`` in ``out`` whose planning has no wall-time cap (60 s): the
    replays then plan the same on a loaded host, as the experiment's work compute model does."""
    text = config.read_text(encoding="utf-8")
    urdf = str((config.parent / tomllib.loads(text)["robot"]["urdf"]).resolve())
    lines = []
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if key == "urdf":
            line = f"urdf = {json.dumps(urdf)}"
        elif key == "plan_budget_s":
            line = "plan_budget_s = 60.0"
        lines.append(line)
    path = out / "uncapped.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def run(config: Path, artefact: Path, out: Path, plain_walk: float) -> dict[str, str]:
    """Run the experiment and the replays into ``out``; the digest of every output."""
    exp = out / "experiment"
    out.mkdir(parents=True, exist_ok=True)
    replay_config = _uncapped(config, out)
    subprocess.run([*_hexcache(), "experiment", str(config), "--artefact", str(artefact),
                    "--out", str(exp), "--quick", "--scenario", SCENARIOS, "--conditions",
                    CONDITIONS, "--bag", "mcap", "--plain-walk", str(plain_walk),
                    "--jobs", "2"], check=True)
    digest: dict[str, str] = {}
    for folder in sorted(p for p in exp.iterdir() if p.is_dir()):
        for name, fn in (("runs.csv", _csv_digest), ("plain.csv", _csv_digest),
                         ("traces.npz", _npz_digest)):
            if (folder / name).exists():
                digest[f"{folder.name}/{name}"] = fn(folder / name)
        for bag in sorted((folder / "bags").iterdir()) if (folder / "bags").exists() else []:
            rep = out / "replay" / folder.name / bag.name
            subprocess.run([*_hexcache(), "replay", str(replay_config), "--artefact",
                            str(artefact),
                            "--bag", str(bag), "--out", str(rep), "--seed", "1000", "--quiet"],
                           check=True, stdout=subprocess.DEVNULL)
            digest[f"{folder.name}/replay/{bag.name}/events.jsonl"] = \
                _json_lines_digest(rep / "events.jsonl")
            digest[f"{folder.name}/replay/{bag.name}/summary.json"] = \
                _json_digest(rep / "summary.json")
    return digest


def compare(a: Path, b: Path) -> int:
    """Print the entries that differ; 0 when the two digests are equal."""
    da, db = (json.loads(p.read_text(encoding="utf-8"))["digest"] for p in (a, b))
    differ = sorted(k for k in set(da) | set(db) if da.get(k) != db.get(k))
    for k in differ:
        print(f"differs: {k}")
    print(f"{len(da)} entries, {len(differ)} differ")
    return 1 if differ else 0


app = bench_app(__doc__)


@app.command()
def main(config: ConfigArg = CONFIG,
         artefact: Annotated[Path | None, typer.Argument(
             metavar="ARTEFACT", dir_okay=False, show_default=False,
             help="The artefact the experiment and the replays use.")] = None,
         out: Annotated[Path | None, typer.Option(
             metavar="FOLDER", file_okay=False, show_default=False,
             help="Folder of this run's outputs and its digest.json.")] = None,
         plain_walk: Annotated[float, typer.Option(
             metavar="S", help="Seconds of plain walking per condition.")] = 5.0,
         compare_: Annotated[tuple[Path, Path] | None, typer.Option(
             "--compare", metavar="A.json B.json",
             help="Compare two digests instead (exit 1 when they differ).")] = None) -> None:
    if compare_ is not None:
        raise typer.Exit(compare(*compare_))
    if artefact is None or out is None:
        raise typer.BadParameter("give CONFIG ARTEFACT --out FOLDER, or --compare A B")
    digest = run(config, artefact, out, plain_walk)
    path = write_json(out, "digest.json", {"digest": digest})
    print(f"{len(digest)} entries -> {path}")


if __name__ == "__main__":
    app()
