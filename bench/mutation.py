"""Benchmark: how many plausible one-line bugs in hexrun's runtime modules the tests catch.

Run: ``python bench/mutation.py [--out FOLDER] [--module NAME ...] [--sample N] [--seed S]``
(needs ``pip install "cosmic-ray>=8.9,<9"``). For each target module of
``bench/mutation_targets.toml`` (the module and the test files that cover it), cosmic-ray
makes its mutants, those of the plausible operators only (a comparison swapped, a boolean
operator or ``not`` changed, a number off by one, ``+``/``-`` or ``*``/``/`` swapped, a loop
skipped, a ``break``/``continue`` swapped; the operators that make code no one would write,
such as ``+`` to ``<<``, are left out because they crash at once and would flatter the
score), optionally a seeded sample of N of them, and runs the module's tests against each,
stopping at the first failure. Everything runs in a temporary copy of the tracked tree, so
the working tree is never mutated. Mutants listed in the targets file as equivalent (with
why) leave the denominator. Writes ``FOLDER/mutation.json`` (per module: killed, survived,
timed out, equivalent, score, and every survivor's line) and prints a table.
"""

from __future__ import annotations

import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Annotated

import typer
from _common import OUT, OutOption, bench_app, machine, write_json

ROOT = Path(__file__).resolve().parents[1]
TARGETS = ROOT / "bench" / "mutation_targets.toml"

PLAUSIBLE = re.compile(
    r"core/("
    r"ReplaceComparisonOperator_\w+"
    r"|ReplaceAndWithOr|ReplaceOrWithAnd|AddNot|ReplaceUnaryOperator_Delete_Not"
    r"|ReplaceTrueWithFalse|ReplaceFalseWithTrue"
    r"|NumberReplacer"
    r"|ReplaceBinaryOperator_(Add_Sub|Sub_Add|Mul_Div|Div_Mul|FloorDiv_Div|Div_FloorDiv)"
    r"|ReplaceUnaryOperator_USub_UAdd|ReplaceUnaryOperator_Delete_USub"
    r"|ZeroIterationForLoop|ReplaceBreakWithContinue|ReplaceContinueWithBreak"
    r")$")


def _cosmic_ray() -> str:
    exe = Path(sys.executable).with_name("cosmic-ray")
    if not exe.exists():
        raise SystemExit('mutation: cosmic-ray is not installed: pip install "cosmic-ray>=8.9,<9"')
    return str(exe)


def _copy_tree(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True,
                           capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def _line(path: Path, row: int) -> str:
    return path.read_text(encoding="utf-8").splitlines()[row - 1].strip()


def _mutant_line(diff: str | None) -> str:
    """The mutated line of a cosmic-ray diff, stripped ("" if there is none)."""
    for line in (diff or "").splitlines():
        if line.startswith("+") and not line.startswith("+++"):
            return line[1:].strip()
    return ""


def _same(a: str, b: str) -> bool:
    """Two source lines alike but for spaces (cosmic-ray's unparser spaces them its way)."""
    return "".join(a.split()) == "".join(b.split())


def _equivalent(target: dict, path: Path, mutation: dict, mutant: str) -> str | None:
    """Why this mutant is equivalent, if the targets file says it is: an entry names the
    operator and the line as written, and may name the mutated line (``mutant``) when only
    one of the operator's mutations of that line is equivalent."""
    text = _line(path, mutation["start_pos"][0])
    for eq in target.get("equivalent", []):
        if eq["operator"] == mutation["operator_name"].removeprefix("core/") and \
                eq["line"] == text and ("mutant" not in eq or _same(eq["mutant"], mutant)):
            return eq["why"]
    return None


def run_module(name: str, target: dict, work: Path, sample: int | None, seed: int,
               timeout: float) -> dict:
    """Mutate one module in ``work`` (a copy of the tree) and run its tests on each mutant."""
    module = work / target["module"]
    tests = " ".join(target["tests"])
    config = work / f"cr_{name}.toml"
    config.write_text(
        "[cosmic-ray]\n"
        f'module-path = "{module}"\n'
        f"timeout = {timeout}\n"
        "excluded-modules = []\n"
        f'test-command = "{sys.executable} -m pytest -x -q -p no:cacheprovider '
        f'-p no:randomly {tests}"\n'
        '[cosmic-ray.distributor]\nname = "local"\n', encoding="utf-8")
    session = work / f"cr_{name}.sqlite"
    cr = _cosmic_ray()
    subprocess.run([cr, "init", str(config), str(session)], cwd=work, check=True)
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    with use_db(str(session), WorkDB.Mode.open) as db:
        # cosmic-ray's job ids are random: the sample is drawn over what each mutant is
        # (operator and occurrence), so that a seed draws the same mutants every run
        specs = [(item.job_id, item.mutations[0].operator_name,
                  int(item.mutations[0].occurrence)) for item in db.work_items]
        plausible = sorted((op, k, job) for job, op, k in specs if PLAUSIBLE.match(op))
        chosen = plausible
        if sample is not None and sample < len(chosen):
            chosen = sorted(random.Random(f"{seed}:{name}").sample(plausible, sample))
        keep = [job for _, _, job in chosen]
        kept = set(keep)
        for job, _, _ in specs:
            if job not in kept:
                db.set_result(job, WorkResult(output="not run: implausible or not sampled",
                                              worker_outcome=WorkerOutcome.SKIPPED))
    t0 = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(work)}
    subprocess.run([cr, "exec", str(config), str(session)], cwd=work, check=True, env=env)
    dump = subprocess.run([cr, "dump", str(session)], cwd=work, check=True,
                          capture_output=True, text=True).stdout
    counts = {"killed": 0, "survived": 0, "crashed": 0, "error": 0, "equivalent": 0}
    survivors, equivalents, errors = [], [], []
    for line in dump.splitlines():
        item, result = json.loads(line)
        worker = (result or {}).get("worker_outcome")
        if worker == "skipped":
            continue
        m = item["mutations"][0]
        mutant = _mutant_line((result or {}).get("diff"))
        entry = {"where": f"{target['module']}:{m['start_pos'][0]}",
                 "operator": m["operator_name"].removeprefix("core/"),
                 "line": _line(ROOT / target["module"], m["start_pos"][0]),
                 "mutant": mutant, "function": m.get("definition_name")}
        why = _equivalent(target, ROOT / target["module"], m, mutant)
        outcome = (result or {}).get("test_outcome")
        if why is not None:
            counts["equivalent"] += 1
            equivalents.append({**entry, "why": why, "outcome": outcome})
        elif worker == "abnormal" or outcome == "incompetent":
            counts["crashed"] += 1  # the mutant crashes or hangs the tests: caught
        elif worker != "normal":
            counts["error"] += 1  # the mutation could not be run: not judged
            errors.append({**entry, "worker": worker})
        elif outcome == "killed":
            counts["killed"] += 1
        else:
            counts["survived"] += 1
            survivors.append(entry)
    caught = counts["killed"] + counts["crashed"]
    judged = caught + counts["survived"]
    return {**counts, "mutants": len(keep), "plausible": len(plausible), "all": len(specs),
            "score": caught / judged if judged else None,
            "seconds": time.perf_counter() - t0, "survivors": survivors,
            "equivalents": equivalents, "errors": errors}


app = bench_app(__doc__)


@app.command()
def main(out: OutOption = OUT,
         module: Annotated[list[str] | None, typer.Option(
             help="A target of bench/mutation_targets.toml (repeat; default: all).")] = None,
         sample: Annotated[int | None, typer.Option(
             min=1, help="A seeded sample of this many plausible mutants per module.")] = None,
         seed: Annotated[int, typer.Option(help="The sample's seed.")] = 0,
         merge: Annotated[bool, typer.Option(
             "--merge", help="Keep the other modules of OUT/mutation.json (same sample and "
             "seed): re-run only the modules whose tests changed.")] = False) -> None:
    targets = tomllib.loads(TARGETS.read_text(encoding="utf-8"))["target"]
    names = module or sorted(targets)
    unknown = [n for n in names if n not in targets]
    if unknown:
        raise typer.BadParameter(f"unknown module {unknown[0]!r}; known: "
                                 f"{', '.join(sorted(targets))}", param_hint="--module")
    report: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="hexstab-mutation-") as tmp:
        work = Path(tmp)
        _copy_tree(work)
        for name in names:
            report[name] = run_module(name, targets[name], work, sample, seed,
                                      float(targets[name].get("timeout_s", 300)))
            r = report[name]
            score = "-" if r["score"] is None else f"{100 * r['score']:.1f} %"
            print(f"{name:14s} {r['mutants']:4d} mutants  killed {r['killed']:4d}  crashed "
                  f"{r['crashed']:3d}  survived {r['survived']:3d}  equivalent "
                  f"{r['equivalent']:3d}  score {score}  ({r['seconds']:.0f} s)", flush=True)
    earlier = out / "mutation.json"
    if merge and earlier.exists():
        old = json.loads(earlier.read_text(encoding="utf-8"))
        if (old.get("sample"), old.get("seed")) != (sample, seed):
            raise typer.BadParameter(f"{earlier} holds another sample or seed",
                                     param_hint="--merge")
        report = dict(sorted({**old["modules"], **report}.items()))
    caught = sum(r["killed"] + r["crashed"] for r in report.values())
    judged = caught + sum(r["survived"] for r in report.values())
    path = write_json(out, "mutation.json", {
        "machine": machine(), "sample": sample, "seed": seed,
        "summary": {"caught": caught, "judged": judged, "target_score": 0.85},
        "modules": report})
    print(f"all: {caught} of {judged} non-equivalent mutants caught "
          f"({100 * caught / max(judged, 1):.1f} %) -> {path}")


if __name__ == "__main__":
    app()
