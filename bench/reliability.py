"""Reliability checks of hexstab (issue 6): bad artefacts, bad sensor data, a long walk.

Run::

    python bench/reliability.py --fuzz 10000        # mutated golden artefacts (§1)
    python bench/reliability.py --ticks 10000       # random sensor tick sequences (§3)
    python bench/reliability.py --long-run 3600     # one simulated hour with slips (§3)
    python bench/reliability.py --fuzz-case 123     # replay one fuzz case, with a traceback

Each section prints a summary and is merged into ``reliability.json`` in ``--out FOLDER``
(default ``artifacts/bench/``); ``--ticks`` and ``--long-run`` take the ARTEFACT argument
(default ``artifacts/phantomx_tripod.h5``, else a small one built first).

- ``--fuzz N``: N mutations of ``tests/data/golden_v1.0.h5`` (``hexsim.synthetic.artefact_fuzz``),
  each loaded by ``hexrun.artefact.reader.load`` in worker processes watched by this one, so
  that a crash (a signal) or a hang (no answer within ``--timeout`` s) is recorded against
  its case and the run goes on. Counts per outcome: ``loaded``, each HexstabError class,
  ``foreign:<class>`` (any other exception: a bug), ``crash``, ``hang``.
- ``--ticks N``: N random sequences of sensor calls (``hexsim.synthetic.sensor_streams``) fed to a
  fresh Stabiliser each; invariant violations, decisions and the maximum call time.
- ``--long-run S``: S seconds of simulated walking with a slip every ~20 s
  (``hexsim.synthetic.sensor_streams``), in a fresh process: VmRSS at the start and the end, the
  largest stable list, call times, recoveries; the process's stderr is searched for
  nanobind's "leaked" messages at exit.
"""

from __future__ import annotations

import faulthandler
import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Annotated, Any

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import typer
from _common import ARTEFACT, CONFIG, OUT, OutOption, bench_app, machine, write_json

import hexsim.synthetic.artefact_fuzz as fz
import hexsim.synthetic.long_walk as lw
import hexsim.synthetic.sensor_streams as ss
from hexsim.synthetic.draw import RngDraw

BAD = ("crash", "hang")
TICK_OVERHEAD = 0.05
"""[s] a call may take the planning budget plus this (densify, timing, a detection)."""


# --------------------------------------------------------------------------- fuzz
SELFTEST = "HEXSTAB_FUZZ_SELFTEST"
"""Environment variable, e.g. ``"3:crash,7:hang"``: the worker crashes (SIGSEGV) or hangs
on those cases instead of loading them -- to check that the watcher catches both."""


def _selftest_action(case: int) -> str:
    actions = dict(item.split(":") for item in os.environ.get(SELFTEST, "").split(",") if item)
    return actions.get(str(case), "")


def _fuzz_worker(first: int, stop: int, seed: int) -> None:
    """Run cases [first, stop) and report each as a JSON line (``start`` before loading)."""
    faulthandler.enable()  # a crash leaves its C-level stack in the stderr file
    golden = fz.Golden.read()
    with tempfile.TemporaryDirectory(prefix="hexstab-fuzz-") as tmp:
        out = Path(tmp) / "case.h5"
        for case in range(first, stop):
            print(json.dumps({"start": case}), flush=True)
            try:
                family, description, check_points = fz.mutate(fz.RngDraw(seed, case), golden,
                                                              out)
            except Exception as exc:  # a bug of the mutator, not of the reader
                print(json.dumps({"case": case, "family": "?", "outcome":
                                  f"mutator-error:{type(exc).__name__}", "detail": str(exc),
                                  "description": "", "seconds": 0.0}), flush=True)
                continue
            action = _selftest_action(case)
            if action == "crash":
                os.kill(os.getpid(), signal.SIGSEGV)
            elif action == "hang":
                time.sleep(3600)
            t0 = time.perf_counter()
            kind, detail = fz.outcome(out, check_points)
            print(json.dumps({"case": case, "family": family, "outcome": kind,
                              "detail": detail, "description": description,
                              "seconds": time.perf_counter() - t0}), flush=True)


def _supervise(cases: range, seed: int, timeout: float, records: list[dict[str, Any]],
               lock: threading.Lock) -> None:
    """Run ``cases`` in worker processes; a dead or silent worker is replaced after its
    current case, which is recorded as a crash or a hang."""
    case = cases.start
    while case < cases.stop:
        with tempfile.TemporaryFile("w+") as err:
            proc = subprocess.Popen(
                [sys.executable, str(Path(__file__).resolve()), "--fuzz-worker",
                 f"{case}:{cases.stop}", "--seed", str(seed)],
                stdout=subprocess.PIPE, stderr=err, text=True)
            lines: queue.Queue[str | None] = queue.Queue()

            def pump(stream: Any = proc.stdout, sink: queue.Queue[str | None] = lines) -> None:
                for line in stream:
                    sink.put(line)
                sink.put(None)

            reader = threading.Thread(target=pump, daemon=True)
            reader.start()
            current: int | None = None
            while True:
                try:
                    line = lines.get(timeout=timeout)
                except queue.Empty:
                    proc.kill()  # the worker this thread started
                    proc.wait()
                    bad = {"case": current if current is not None else case, "outcome": "hang",
                           "detail": f"no answer within {timeout:g} s"}
                    break
                if line is None:
                    proc.wait()
                    bad = None
                    if current is not None:
                        err.seek(0)
                        bad = {"case": current, "outcome": "crash",
                               "detail": f"exit {proc.returncode}: {err.read()[-800:]}"}
                    break
                record = json.loads(line)
                if "start" in record:
                    current = record["start"]
                    continue
                current = None
                case = record["case"] + 1
                with lock:
                    records.append(record)
            reader.join(timeout=5.0)  # at end of file: the worker has gone
            proc.stdout.close()  # type: ignore[union-attr]
            if bad is not None:
                with tempfile.TemporaryDirectory() as tmp:  # what the case was, to report it
                    replay = fz.mutate(fz.RngDraw(seed, bad["case"]), fz.Golden.read(),
                                       Path(tmp) / "replay.h5")
                bad.update(family=replay[0], description=replay[1])
                with lock:
                    records.append(bad)
                case = bad["case"] + 1
            elif case < cases.stop and proc.returncode != 0:
                case = cases.stop  # the worker failed outside any case (start-up): give up


def fuzz(n: int, *, seed: int = 0, jobs: int = 2, timeout: float = 30.0) -> dict[str, Any]:
    """Load ``n`` mutated golden artefacts (cases 0..n-1 of ``seed``) in ``jobs`` workers."""
    t0 = time.perf_counter()
    records: list[dict[str, Any]] = []
    lock = threading.Lock()
    step = -(-n // jobs)
    threads = [threading.Thread(target=_supervise, args=(range(lo, min(n, lo + step)), seed,
                                                         timeout, records, lock))
               for lo in range(0, n, step)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    outcomes = Counter(r["outcome"] for r in records)
    families: dict[str, Counter[str]] = {}
    for r in records:
        families.setdefault(r.get("family", "?"), Counter())[r["outcome"]] += 1
    failures = sorted((r for r in records if r["outcome"] in BAD
                       or r["outcome"].startswith(("foreign:", "mutator-error:"))),
                      key=lambda r: r["case"])
    slowest = max(records, key=lambda r: r.get("seconds", 0.0), default={})
    return {
        "cases": len(records), "requested": n, "seed": seed,
        "seconds": time.perf_counter() - t0,
        "outcomes": dict(outcomes.most_common()),
        "by_family": {k: dict(v.most_common()) for k, v in sorted(families.items())},
        "failures": failures[:50], "n_failures": len(failures),
        "slowest_load_s": slowest.get("seconds", 0.0),
        "slowest_case": {k: slowest.get(k) for k in ("case", "family", "description")},
    }


def print_fuzz(r: dict[str, Any]) -> None:
    print(f"fuzz: {r['cases']} cases (seed {r['seed']}) in {r['seconds']:.1f} s; slowest load "
          f"{r['slowest_load_s'] * 1e3:.1f} ms")
    for kind, count in r["outcomes"].items():
        print(f"  {kind:32s} {count:7d}")
    print(f"  failures (crash, hang, foreign): {r['n_failures']}")
    for f in r["failures"][:20]:
        print(f"    case {f['case']} [{f.get('family')}] {f['outcome']}: {f.get('description')}"
              f" -> {f.get('detail', '')[:160]}")
        print(f"      replay: python bench/reliability.py --fuzz-case {f['case']} "
              f"--seed {r['seed']}")


def replay_case(case: int, seed: int) -> int:
    """Write fuzz case ``case`` to ./fuzz_case_<case>.h5 and load it with a traceback."""
    from hexrun.artefact.reader import load

    out = Path(f"fuzz_case_{case}.h5").resolve()
    family, description, check_points = fz.mutate(fz.RngDraw(seed, case), fz.Golden.read(), out)
    print(f"case {case} [{family}]: {description}; check_points={check_points!r} -> {out}")
    load(out, check_points=check_points)  # raises with the full traceback
    print("loaded")
    return 0


# --------------------------------------------------------------------------- runtime
def runtime_artefact(given: Path | None) -> Path:
    """The artefact the runtime checks use: ``given``, else the default one, else a small
    one built now (24 seeds x 150 nodes, as the tests' ``runtime_artefact``)."""
    if given:
        return Path(given)
    if ARTEFACT.exists():
        return ARTEFACT
    from hexcache.build import build_cache
    from hexrun.config import load_config

    out = Path(tempfile.mkdtemp(prefix="hexstab-reliability-")) / "cache.h5"
    build_cache(load_config(CONFIG), out, seeds=24,
                nodes_per_tree=150, jobs=2)
    return out


def ticks(n: int, artefact: Path, *, seed: int = 0, plan_budget: float = 0.02
          ) -> dict[str, Any]:
    """``n`` random tick sequences, each fed to a fresh Stabiliser and checked."""
    from hexrun.artefact.reader import load
    from hexrun.config import RuntimeConfig
    from hexrun.stabiliser import Stabiliser

    cache = load(artefact)
    world = ss.World.of(cache, seed=seed)
    config = RuntimeConfig(plan_budget=plan_budget, seed=seed, estimate_ground=False)  # level L
    budget = plan_budget + TICK_OVERHEAD
    t0 = time.perf_counter()
    calls: list[float] = []
    kinds: Counter[str] = Counter()
    violations: list[dict[str, Any]] = []
    slowest = (0.0, "")
    for case in range(n):
        stab = Stabiliser(cache, config)
        checker = ss.Checker(stab, budget)
        checker.run(ss.tick_sequence(RngDraw(seed, case), world))
        stab.close()
        calls += checker.call_times
        if checker.slowest[0] > slowest[0]:
            slowest = (checker.slowest[0], f"case {case}: {checker.slowest[1]}")
        kinds.update(checker.kinds)
        violations += [{"case": case, "violation": v} for v in checker.violations]
    arr = np.array(calls)
    return {"sequences": n, "calls": len(calls), "seed": seed, "artefact": str(artefact),
            "plan_budget_s": plan_budget, "budget_s": budget,
            "seconds": time.perf_counter() - t0, "decisions": dict(kinds.most_common()),
            "call_ms": {"median": float(np.median(arr) * 1e3),
                        "p99": float(np.percentile(arr, 99) * 1e3),
                        "max": float(arr.max() * 1e3)},
            "slowest_call": slowest[1],
            "n_violations": len(violations), "violations": violations[:50]}


def print_ticks(r: dict[str, Any]) -> None:
    c = r["call_ms"]
    print(f"ticks: {r['sequences']} sequences, {r['calls']} calls in {r['seconds']:.1f} s; call "
          f"time median {c['median']:.3f} ms, p99 {c['p99']:.2f} ms, MAX {c['max']:.2f} ms "
          f"(budget {r['budget_s'] * 1e3:.0f} ms = plan budget {r['plan_budget_s'] * 1e3:.0f} "
          f"ms + {TICK_OVERHEAD * 1e3:.0f} ms)")
    print("  decisions: " + ", ".join(f"{k} {v}" for k, v in r["decisions"].items()))
    print(f"  slowest call: {r['slowest_call']}")
    print(f"  violations: {r['n_violations']}")
    for v in r["violations"][:20]:
        print(f"    case {v['case']}: {v['violation']}")


def long_run(seconds: float, artefact: Path, *, seed: int = 0) -> dict[str, Any]:
    """The long walk in a fresh process, whose stderr is searched for nanobind's leak
    report at exit."""
    run = subprocess.run([sys.executable, str(Path(__file__).resolve()), str(artefact),
                          "--long-run-worker", str(seconds), "--seed", str(seed)],
                         capture_output=True, text=True, check=False)
    if run.returncode != 0:
        raise RuntimeError(f"the long run failed ({run.returncode}): {run.stderr[-2000:]}")
    r = json.loads(run.stdout)
    r["leak_lines"] = [line for line in run.stderr.splitlines() if "leak" in line.lower()]
    r["artefact"] = str(artefact)
    return r


def _long_run_worker(seconds: float, artefact: Path, seed: int) -> None:
    from hexrun.artefact.reader import load

    result = lw.long_walk(load(artefact), seconds, seed=seed)
    print(json.dumps(result))


def long_run_problems(r: dict[str, Any], *, max_growth_kib: int = 3072) -> list[str]:
    """What is wrong with a long run (empty: nothing): memory, the list, leaks, faults."""
    problems = []
    trace = r["rss_trace_kib"]
    warm = trace[1][1] if len(trace) > 2 else trace[0][1]  # after the first minute
    growth = r["rss_kib"]["end"] - warm
    if growth > max_growth_kib:
        problems.append(f"VmRSS grew by {growth} KiB after the first minute")
    if r["stable_list_max"] > r["stable_list_bound"]:
        problems.append(f"stable list reached {r['stable_list_max']} sets, bound "
                        f"{r['stable_list_bound']}")
    if r["leak_lines"]:
        problems.append(f"leak report at exit: {r['leak_lines'][:3]}")
    if r["not_recovered"]:
        problems.append(f"{r['not_recovered']} of {r['slips']} slips not recovered")
    if set(r["faults"]) - {"waiting for joints", "waiting for IMU"}:
        problems.append(f"faults: {r['faults']}")
    return problems


def print_long_run(r: dict[str, Any]) -> None:
    c, m = r["call_ms"], r["rss_kib"]
    trace = r["rss_trace_kib"]
    print(f"long run: {r['simulated_s']:.0f} s simulated in {r['wall_s']:.1f} s, {r['calls']} "
          f"calls; call time median {c['median']:.3f} ms, p99.9 {c['p999']:.2f} ms, MAX "
          f"{c['max']:.2f} ms")
    print(f"  slips {r['slips']}, plans {r['plans']}, recovered {r['recovered']}, not "
          f"recovered {r['not_recovered']}; t_rec median {r['t_rec_s']['median']} s")
    print(f"  VmRSS start {m['start']} KiB, after 1 min {trace[1][1] if len(trace) > 1 else '-'}"
          f" KiB, end {m['end']} KiB (min {m['min']}, max {m['max']})")
    print(f"  stable list max {r['stable_list_max']} (bound {r['stable_list_bound']}); events "
          f"in memory {r['events_in_memory']}; decisions {r['decisions']}; faults "
          f"{r['faults']}")
    print(f"  leak lines at exit: {len(r['leak_lines'])}")
    for p in long_run_problems(r):
        print(f"  PROBLEM: {p}")


# --------------------------------------------------------------------------- output
def _save(sections: dict[str, Any], out: Path) -> None:
    path = write_json(out, "reliability.json", {"machine": machine(), **sections}, merge=True)
    print(f"-> {path}")


app = bench_app(__doc__)


@app.command()
def main(
    ctx: typer.Context,
    artefact: Annotated[Path | None, typer.Argument(
        metavar="ARTEFACT", show_default=False, dir_okay=False,
        help="Artefact for --ticks and --long-run (default artifacts/phantomx_tripod.h5, "
             "else a small one built first).")] = None,
    fuzz_n: Annotated[int | None, typer.Option("--fuzz", metavar="N",
                                               help="Fuzz cases to run.")] = None,
    fuzz_case: Annotated[int | None, typer.Option(metavar="I",
                                                  help="Replay one fuzz case.")] = None,
    fuzz_worker: Annotated[str | None, typer.Option(hidden=True)] = None,
    ticks_n: Annotated[int | None, typer.Option("--ticks", metavar="N",
                                                help="Random tick sequences to check.")] = None,
    plan_budget: Annotated[float, typer.Option(
        help="Planning budget of the --ticks Stabiliser [s].")] = 0.02,
    long_run_s: Annotated[float | None, typer.Option("--long-run", metavar="S",
                                                     help="Simulated seconds to walk.")] = None,
    long_run_worker: Annotated[float | None, typer.Option(
        metavar="S", help="Walk S simulated seconds in this process and print the JSON.")
    ] = None,
    seed: Annotated[int, typer.Option(help="The random choices' seed.")] = 0,
    jobs: Annotated[int, typer.Option(help="Fuzz worker processes.")]
    = min(2, os.cpu_count() or 1),
    timeout: Annotated[float, typer.Option(
        help="A fuzz case with no answer after this long is a hang [s].")] = 30.0,
    out: OutOption = OUT,
) -> None:
    if fuzz_worker:
        first, stop = (int(v) for v in fuzz_worker.split(":"))
        _fuzz_worker(first, stop, seed)
        return
    if fuzz_case is not None:
        raise typer.Exit(replay_case(fuzz_case, seed))
    if long_run_worker is not None:
        _long_run_worker(long_run_worker, runtime_artefact(artefact), seed)
        return
    sections: dict[str, Any] = {}
    failed = False
    if fuzz_n:
        sections["fuzz"] = r = fuzz(fuzz_n, seed=seed, jobs=jobs, timeout=timeout)
        print_fuzz(r)
        failed |= r["n_failures"] > 0
    if ticks_n or long_run_s:
        artefact = runtime_artefact(artefact)
    if ticks_n:
        sections["ticks"] = r = ticks(ticks_n, artefact, seed=seed, plan_budget=plan_budget)
        print_ticks(r)
        failed |= r["n_violations"] > 0
    if long_run_s:
        sections["long_run"] = r = long_run(long_run_s, artefact, seed=seed)
        print_long_run(r)
        failed |= bool(long_run_problems(r))
    if not sections:
        typer.echo(ctx.get_help())
        raise typer.Exit(2)
    _save(sections, out)
    raise typer.Exit(1 if failed else 0)


if __name__ == "__main__":
    app()
