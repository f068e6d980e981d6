"""Benchmark: the robot-side runtime -- recovery planning, import, artefact load and memory.

Run: ``python bench/runtime.py [ARTEFACT] [--out FOLDER]``. Prints tables and writes
``runtime.json`` (into ``artifacts/bench/`` by default); ``--only SECTION`` runs some sections
(``--slips N`` fewer slips: a check that they run); ``python bench/runtime.py ARTEFACT --load``
measures only the import, load and memory of another artefact (e.g. a 10^6-point one) and
adds it to the ``runtime.json`` already there.
Targets (issue): recovery success >= 99 % within 50 ms and a median plan time <= 5 ms; the
paper reports 0.11 s on average for RRT-Connect on a Pandaboard.

Recovery workload: synthetic slips -- a gait-cycle configuration with one stance leg's tip
displaced 20-80 mm along the ground in L (IK re-solved for that leg), the body orientation
the model predicts for it taken as the measurement -- kept when outside M_constr, i.e. when
the detector would fire. Each slip gets the candidate list Algorithm 1 would have built just
before it: k = 5 points of P drawn at random (seeded) within r = 0.15 rad of the pre-slip
configuration, then the pre-slip configuration itself. Candidates are tried in order, 50 ms
each, until one is solved (Algorithm 2).

Planners compared on the same slips in the same run:
- ``hexrun``: RecoveryPlanner as shipped (straight segment first, then RRT-Connect with the
  vectorised edge validator, shortcutting);
- ``hexrun_rrt``: the same without the straight-segment answer (always grows trees);
- ``plain_ompl``: RRT-Connect with OMPL's DiscreteMotionValidator at the default resolution and
  a per-state Python checker calling the same validity rule (same range), no simplification;
- ``plain_ompl_fine``: the same with the resolution set to the artefact's check step (the
  guarantee hexrun gives), on the first ``n_fine`` slips only (it is slow).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Annotated, Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import typer
from _common import (
    ARTEFACT,
    CONFIG,
    OUT,
    ArtefactArg,
    OutOption,
    bench_app,
    machine,
    per_call_us,
    write_json,
)
from ompl import base as ob
from ompl import geometric as og

import hexrun.recovery.ompl_planner as op
from hexrun.recovery.query import PlanResult, Query
from hexsim.synthetic.slips import Slip, synthetic_slips

DEFAULT_ARTEFACT = ARTEFACT
DEFAULT_CONFIG = CONFIG


# --------------------------------------------------------------------------- baseline
class BaselinePlanner(op.RecoveryPlanner):
    """Plain OMPL RRT-Connect with a per-state Python checker (the comparison baseline).

    OMPL's default motion validator (DiscreteMotionValidator) at the default state validity
    checking resolution (1 % of the space's maximum extent), the same validity rule called on
    one state at a time, no straight-line answer, no simplification. Its own set-up and
    solve; ``plan``'s input checks, the release after each query and the lifetime (``close``,
    context manager) are those of hexrun's ``RecoveryPlanner``.

    Args:
        cmap: the constraint map. seed: process-wide OMPL seed. range_: RRT-Connect step [rad]
        (None: OMPL's default, 20 % of the maximum extent). resolution_rad: spacing of the
        checked states on an edge [rad] (None: OMPL's default).
    """

    def __init__(self, cmap: Any, *, seed: int = 0, range_: float | None = op.DEFAULT_RANGE,
                 resolution_rad: float | None = None) -> None:
        self.ompl_seed = op.seed_ompl(seed)
        model = cmap.model
        self.nq = model.nq
        self.straight_line_first = False
        self._query = Query(cmap)
        self._space = op._space(model.lower, model.upper)
        self._si = ob.SpaceInformation(self._space)
        self._si.setStateValidityChecker(
            op._state_checker(self._query, self.nq, ends_known=False, deferred=False))
        if resolution_rad is not None:
            self._si.setStateValidityCheckingResolution(
                float(resolution_rad) / self._si.getMaximumExtent())
        self._si.setup()
        self.resolution_rad = (self._si.getStateValidityCheckingResolution()
                               * self._si.getMaximumExtent())  # [rad]
        self._planner = og.RRTConnect(self._si)
        if range_ is not None:
            self._planner.setRange(float(range_))
        self._pdef = ob.ProblemDefinition(self._si)
        self._planner.setProblemDefinition(self._pdef)
        self._planner.setup()
        self._start = self._si.allocState()
        self._goal = self._si.allocState()
        self._closed = False
        op._open_planners.add(self)

    def _plan(self, problem: Any, budget: float, t0: float) -> Any:
        """Plain RRT-Connect solve within ``budget`` [s]."""
        query = self._query
        query.reset(problem, t0 + budget)
        nq = self.nq
        self._start[0:nq] = problem.start.tolist()
        self._goal[0:nq] = problem.goal.tolist()
        self._pdef.setStartAndGoalStates(self._start, self._goal)
        ptc = ob.plannerOrTerminationCondition(
            ob.timedPlannerTerminationCondition(budget),
            ob.PlannerTerminationCondition(lambda: query.error is not None))
        status = op._status_of(self._planner.solve(ptc))
        del ptc
        if query.error is not None:
            status = "error"
        path = None
        if status == "solved" and self._pdef.hasExactSolution():
            path = op._path_array(self._pdef.getSolutionPath(), nq)
        elif status == "solved":
            status = "timeout"
        return PlanResult(status, path, time.perf_counter() - t0, query.states,
                             "plain RRT-Connect" if status == "solved" else status)


# --------------------------------------------------------------------------- workload
def candidate_list(cache: Any, q_pre: np.ndarray, rng: np.random.Generator, *, k: int,
                   radius: float) -> np.ndarray:
    """Algorithm 1's set for c_current = q_pre, drawn by the runtime's own StableList
    (its KD radius query and randomSelect): up to k points of P within r, then q_pre."""
    from hexrun.stable_list.populate import StableList

    stable = StableList(cache.index, cache.points, radius, k, 1, rng)
    stable.populate(q_pre)
    return np.array([c.q for c in stable.candidates()])


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def _run_planner(cache: Any, planner: Any, slips: list[Slip],
                 candidates: list[np.ndarray], budget: float, total_budget: float
                 ) -> dict[str, Any]:
    from hexrun.recovery import build_recovery_problem, validity
    from hexrun.recovery.problem import path_states

    step = cache.build["check_step_rad"]
    totals, attempts, states, calls, first_ok = [], [], [], [], []
    statuses: Counter[str] = Counter()
    solved = within = valid_paths = straight = 0
    for slip, cands in zip(slips, candidates, strict=True):
        spent, n_states, tries, done = 0.0, 0, 0, False
        for goal in cands:
            problem = build_recovery_problem(cache.cmap, slip.q, slip.roll, slip.pitch, goal,
                                             check_step=step)
            res = planner.plan(problem, budget)
            tries += 1
            spent += res.plan_time
            n_states += res.states_checked
            calls.append(res.plan_time)
            statuses[res.status] += 1
            if res.status == "solved":
                done = True
                straight += res.message == "straight segment"
                dense = path_states(res.path, step)
                valid_paths += bool(np.all(validity(cache.cmap, problem, dense)))
                break
        first_ok.append(tries == 1 and done)
        solved += done
        within += done and spent <= total_budget
        totals.append(spent)
        attempts.append(tries)
        states.append(n_states)
    n = len(slips)
    return {
        "slips": n,
        "success_rate": solved / n,
        "success_within_total_budget": within / n,
        "first_candidate_success": float(np.mean(first_ok)),
        "median_ms": statistics.median(totals) * 1e3,
        "p95_ms": _pct(totals, 95) * 1e3,
        "mean_ms": float(np.mean(totals)) * 1e3,
        "max_ms": max(totals) * 1e3,
        "median_call_ms": statistics.median(calls) * 1e3,
        "mean_attempts": float(np.mean(attempts)),
        "mean_states_checked": float(np.mean(states)),
        "paths_valid_at_check_step": valid_paths / solved if solved else None,
        "straight_segment_answers": straight / solved if solved else None,
        "statuses": dict(statuses),
    }


def bench_recovery(artefact: str | Path = DEFAULT_ARTEFACT, *, n_slips: int = 240,
                   n_fine: int = 40, seed: int = 0, k: int = 5, radius: float = 0.15,
                   budget: float = 0.05, total_budget: float = 0.05) -> dict[str, Any]:
    """Recovery on synthetic slips, hexrun vs plain OMPL (see the module docstring)."""
    from hexrun.artefact.reader import load
    from hexrun.recovery import RecoveryPlanner, build_recovery_problem, validity

    cache = load(artefact)
    slips = synthetic_slips(cache, n_slips, seed=seed)
    rng = np.random.default_rng(seed + 1)
    candidates = [candidate_list(cache, s.q_pre, rng, k=k, radius=radius) for s in slips]
    planners = {
        "hexrun": RecoveryPlanner(cache.cmap, seed=seed),  # compiled when numba imports
        "hexrun_numpy": RecoveryPlanner(cache.cmap, seed=seed, kernels="numpy"),
        "hexrun_rrt": RecoveryPlanner(cache.cmap, seed=seed, straight_line_first=False),
        "plain_ompl": BaselinePlanner(cache.cmap, seed=seed),
    }
    step = cache.build["check_step_rad"]
    planners["plain_ompl_fine"] = BaselinePlanner(cache.cmap, seed=seed, resolution_rad=step)
    results = {}
    for name, pl in planners.items():
        n = n_fine if name == "plain_ompl_fine" else len(slips)  # slow: a subset
        results[name] = _run_planner(cache, pl, slips[:n], candidates[:n], budget, total_budget)
    for name in ("plain_ompl", "plain_ompl_fine"):
        results[name]["resolution_rad"] = planners[name].resolution_rad
    for pl in planners.values():
        pl.close()
    base, ours = results["plain_ompl"]["median_ms"], results["hexrun"]["median_ms"]
    # the cost of one validity call, for scale
    s0 = slips[0]
    problem = build_recovery_problem(cache.cmap, s0.q, s0.roll, s0.pitch, s0.q_pre,
                                     check_step=cache.build["check_step_rad"])
    edge = np.linspace(s0.q, s0.q_pre, 33)
    return {
        "artefact": str(artefact),
        "workload": {"slips": len(slips), "shift_mm": [20, 80], "k": k, "radius_rad": radius,
                     "budget_per_attempt_s": budget, "total_budget_s": total_budget,
                     "check_step_rad": cache.build["check_step_rad"],
                     "mean_shift_mm": float(np.mean([np.linalg.norm(s.shift)
                                                     for s in slips]) * 1e3)},
        "planners": results,
        "kernels": planners["hexrun"].checks.name,
        "median_ratio_plain_over_hexrun": base / ours if ours > 0 else float("nan"),
        "median_ratio_plain_over_hexrun_numpy": base / results["hexrun_numpy"]["median_ms"],
        "median_ratio_plain_over_hexrun_rrt":
            base / results["hexrun_rrt"]["median_ms"],
        "median_ratio_plain_fine_over_hexrun_rrt":
            results["plain_ompl_fine"]["median_ms"] / results["hexrun_rrt"]["median_ms"],
        "note": "plain_ompl_fine is cut off by the budget (every attempt of an unsolved slip "
                "costs 50 ms), so its ratio is a lower bound; 'straight' counts answers given "
                "by the straight start-goal segment without growing trees",
        "validity_call_us": {
            "1 state": per_call_us(lambda: validity(cache.cmap, problem, s0.q[None]), 200),
            "33 states (one edge)": per_call_us(lambda: validity(cache.cmap, problem, edge),
                                                200),
        },
        "targets": {"success_rate": 0.99, "median_ms": 5.0, "paper_mean_s": 0.11},
    }


# --------------------------------------------------------------------------- the whole call
def tutorial_slip(cache: Any) -> Slip:
    """docs/tutorial.md's slip: at cycle sample 0 the front-left foot 64 mm outwards (45 mm
    forward and 45 mm left in B), the body level."""
    q_pre = np.array(cache.cycle_q[0], dtype=float)
    tips = cache.model.tips_in_body(q_pre)
    tips[0] += (0.045, 0.045, 0.0)
    return Slip(q_pre, cache.model.solve_ik(tips, q_pre), 0.0, 0.0, 0,
                np.array([0.045, 0.045]))


def bench_recover_call(artefact: str | Path = DEFAULT_ARTEFACT, *, n_slips: int = 200,
                       seed: int = 0, max_calls: int = 20) -> dict[str, Any]:
    """What the robot waits for: the stabiliser's calls from the slipped joint sample to the
    ``recover`` decision (detection, the problem, planning, densifying and timing the path),
    after one second of walking up to the slip, for the tutorial's slip and ``n_slips``
    synthetic ones, with the straight segment on and off, on the compiled path (when numba
    imports; the first entries) and the numpy path [ms]."""
    from dataclasses import replace

    from hexrun import Kind, Stabiliser, load, load_runtime_config
    from hexrun.kernels import numba_available

    cache = load(artefact)
    config = load_runtime_config(DEFAULT_CONFIG)
    slips = [tutorial_slip(cache), *synthetic_slips(cache, n_slips, seed=seed)]
    n, period = len(cache.cycle_q), cache.cycle_period
    sample = {tuple(q): i for i, q in enumerate(cache.cycle_q)}
    out: dict[str, Any] = {}
    paths = ["compiled", "numpy"] if numba_available() else ["numpy"]
    runs = [(f"straight segment first{'' if k == paths[0] else ', ' + k}", True, k)
            for k in paths]
    runs += [(f"RRT-Connect always{'' if k == paths[0] else ', ' + k}", False, k) for k in paths]
    for name, straight, kernels in runs:
        stab = Stabiliser(cache, replace(config, straight_line_first=straight, kernels=kernels))
        waits, calls, kinds = [], [], Counter()
        t_base = 0.0
        for slip in slips:
            stab.reset()
            i_pre = sample[tuple(slip.q_pre)]
            t_slip = t_base + period * (2 + i_pre / n)  # the cycle is at q_pre then
            for k in range(35, 0, -1):  # one second of walking up to the slip
                t = t_slip - k / 35
                stab.on_imu(t - 0.001, (1.0, 0.0, 0.0, 0.0))
                stab.on_joints(t, cache.cycle_q[round(t / period * n) % n])
            stab.on_imu_roll_pitch(t_slip - 0.001, slip.roll, slip.pitch)
            wait, t, c = 0.0, t_slip, 0
            while c < max_calls:
                c += 1
                t0 = time.perf_counter()
                d = stab.on_joints(t, slip.q)
                wait += time.perf_counter() - t0
                if d.kind is not Kind.HOLD:
                    break
                t += 1 / 35
                stab.on_imu_roll_pitch(t - 0.001, slip.roll, slip.pitch)
            kinds[d.kind.value] += 1
            if d.kind is Kind.RECOVER:
                waits.append(wait * 1e3)
                calls.append(c)
            t_base = t + period
        stab.close()
        out[name] = {"kernels": kernels, "slips": len(slips), "decisions": dict(kinds),
                     "median_ms": float(np.median(waits)), "p99_ms": _pct(waits, 99),
                     "max_ms": float(np.max(waits)),
                     "tutorial_slip_ms": waits[0] if kinds.get("recover") else None,
                     "calls_to_recover_mean": float(np.mean(calls))}
    return {"workload": {"slips": len(slips), "tutorial_slip": True, "synthetic_seed": seed},
            "calls": out, "targets_ms": {"median": 2.0, "p99": 10.0}}


def _print_recover_call(rc: dict[str, Any]) -> None:
    print(f"the whole call to `recover` ({rc['workload']['slips']} slips, the tutorial's "
          "first): targets median <= 2 ms, p99 <= 10 ms")
    for name, r in rc["calls"].items():
        print(f"  {name:24s} median {r['median_ms']:6.2f} ms, p99 {r['p99_ms']:6.2f} ms, max "
              f"{r['max_ms']:6.2f} ms; tutorial slip {r['tutorial_slip_ms'] or float('nan'):.2f}"
              f" ms; {r['decisions']}, {r['calls_to_recover_mean']:.2f} calls")


# --------------------------------------------------------------------------- import / load
_IMPORT = """
import sys, time
t0 = time.perf_counter()
import hexrun
t1 = time.perf_counter()
import hexrun.recovery  # free when hexrun already imports it (through the stabiliser)
t2 = time.perf_counter()
bad = [m for m in ("typer", "mujoco", "pinocchio", "matplotlib", "hexcache", "hexsim")
       if m in sys.modules]
heavy = [m for m in ("ompl", "h5py", "scipy") if m in sys.modules]
print(t1 - t0, t2 - t1, ",".join(bad) or "-", ",".join(heavy) or "-")
"""

_LOAD = """
import sys, time
from hexrun.artefact.reader import load
def rss(key="VmRSS"):
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith(key))
r0 = rss()
t0 = time.perf_counter()
cache = load(sys.argv[1], forest=sys.argv[2] == "full")
t1 = time.perf_counter()
r1, peak = rss(), rss("VmHWM")
from hexrun.recovery import RecoveryPlanner
planner = RecoveryPlanner(cache.cmap, seed=0, kernels=sys.argv[3])
r2 = rss()
from dataclasses import replace
from hexrun import Stabiliser, load_runtime_config
stab = Stabiliser(cache, replace(load_runtime_config(sys.argv[4]), kernels=sys.argv[3]))
r3 = rss()
print(t1 - t0, r0, r1, r2, peak, r3)
"""


def _python(code: str, *args: str, source: Path | None = None) -> list[str]:
    """``code`` in a fresh process; ``source``: the folder whose ``hexrun`` it imports (an
    earlier commit's, for a before/after row), else this checkout's."""
    env = None if source is None else {**os.environ, "PYTHONPATH": str(source)}
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         check=True, env=env, cwd=source)  # -c puts the cwd first on the path
    return out.stdout.split()


def baseline_source(rev: str, folder: Path) -> Path:
    """``hexrun`` as of git revision ``rev`` of this checkout, unpacked into ``folder``."""
    root = Path(__file__).resolve().parents[1]
    archive = subprocess.run(["git", "-C", str(root), "archive", rev, "hexrun"],
                             capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def bench_import_load_memory(artefact: str | Path = DEFAULT_ARTEFACT, *, runs: int = 5,
                             baseline: str | None = None) -> dict[str, Any]:
    """``import hexrun`` and artefact load in fresh processes; resident memory after load.
    The full load (``load(path)``, with the forest's structure: what ``inspect`` reads) and
    the robot's load (``load(path, forest=False)``) alternate in the same run, each followed
    by a planner on the numpy path; the robot's load is also followed by one on the compiled
    path (numba's own memory); then a ``Stabiliser`` with the default config on the same
    path (the robot's whole process: pools, tracker, planner). With ``baseline`` (a git
    revision), the robot's load of that revision's hexrun takes its turn in the same rounds
    (numpy and compiled), and the section gives its figures under ``before`` with the
    ratios now / before."""
    import tempfile

    from hexrun.kernels import numba_available

    imports = [_python(_IMPORT) for _ in range(runs)]
    loads, robot, robot_compiled = [], [], []
    before: list[list[str]] = []
    before_compiled: list[list[str]] = []
    kernels = ["numpy", "compiled"] if numba_available() else ["numpy"]
    artefact = Path(artefact).resolve()  # the baseline's processes run in its folder
    config = str(Path(DEFAULT_CONFIG).resolve())
    with tempfile.TemporaryDirectory() as tmp:
        source = baseline_source(baseline, Path(tmp)) if baseline else None
        for k in kernels[1:]:  # numba's cache filled first (the baseline's is a new folder)
            for where in {source, None}:
                _python(_LOAD, str(artefact), "robot", k, config, source=where)
        for _ in range(runs):
            loads.append(_python(_LOAD, str(artefact), "full", "numpy", config))
            for k in kernels:
                (robot if k == "numpy" else robot_compiled).append(
                    _python(_LOAD, str(artefact), "robot", k, config))
                if source is not None:
                    (before if k == "numpy" else before_compiled).append(
                        _python(_LOAD, str(artefact), "robot", k, config, source=source))
    bad = sorted({m for row in imports for m in row[2].split(",") if m != "-"})

    def median(rows: list[list[str]], k: int, scale: float = 1.0) -> float | None:
        return statistics.median(float(r[k]) for r in rows) / scale if rows else None

    def robot_rows(numpy_rows: list[list[str]], compiled_rows: list[list[str]]
                   ) -> dict[str, Any]:
        return {"robot_load_s": median(numpy_rows, 0),
                "robot_load_s_all": [float(r[0]) for r in numpy_rows],
                "robot_rss_after_load_mb": median(numpy_rows, 2, 1024),
                "robot_peak_rss_load_mb": median(numpy_rows, 4, 1024),
                "robot_rss_with_planner_mb": median(numpy_rows, 3, 1024),
                "robot_rss_with_compiled_planner_mb": median(compiled_rows, 3, 1024),
                "robot_rss_with_stabiliser_mb": median(numpy_rows, 5, 1024),
                "robot_rss_with_compiled_stabiliser_mb": median(compiled_rows, 5, 1024),
                "robot_load_s_compiled": median(compiled_rows, 0)}

    now = robot_rows(robot, robot_compiled)
    out: dict[str, Any] = {
        **now,
        "import_hexrun_s": statistics.median(float(r[0]) for r in imports),
        "import_hexrun_recovery_s": statistics.median(float(r[1]) for r in imports),
        "workstation_modules_imported": bad,
        "heavy_modules_imported_by_hexrun": imports[0][3].split(",") if imports[0][3] != "-"
        else [],
        "load_s": statistics.median(float(r[0]) for r in loads),
        "load_s_all": [float(r[0]) for r in loads],
        "rss_before_load_mb": statistics.median(int(r[1]) for r in loads) / 1024,
        "rss_after_load_mb": statistics.median(int(r[2]) for r in loads) / 1024,
        "peak_rss_load_mb": median(loads, 4, 1024),
        "rss_with_planner_mb": statistics.median(int(r[3]) for r in loads) / 1024,
        "runs": runs,
    }
    if source is not None:
        then = robot_rows(before, before_compiled)
        out["before"] = {"revision": baseline, **then}
        out["now_over_before"] = {key: now[key] / then[key] for key in now
                                  if isinstance(now[key], float) and then.get(key)}
    return out


_COMPILE = """
import sys, time
from hexrun.artefact.reader import load
cache = load(sys.argv[1])
t0 = time.perf_counter()
from hexrun.recovery import RecoveryPlanner
planner = RecoveryPlanner(cache.cmap, seed=0, kernels="compiled")
print(time.perf_counter() - t0)
"""


def bench_compile(artefact: str | Path = DEFAULT_ARTEFACT, *, runs: int = 3) -> dict[str, Any]:
    """The compiled path's first call: a ``RecoveryPlanner`` made in a fresh process with an
    empty numba cache (``NUMBA_CACHE_DIR`` a new folder: numba compiles every kernel) and
    then with that cache filled (numba loads them), numba's import included [s]."""
    import tempfile

    from hexrun.kernels import numba_available

    if not numba_available():
        return {"numba": False}
    cold, warm = [], []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as folder:
            env = {**os.environ, "NUMBA_CACHE_DIR": folder}
            for times in (cold, warm):
                out = subprocess.run([sys.executable, "-c", _COMPILE, str(artefact)], env=env,
                                     capture_output=True, text=True, check=True)
                times.append(float(out.stdout.split()[-1]))
    return {"numba": True, "cold_cache_s": statistics.median(cold), "cold_cache_s_all": cold,
            "warm_cache_s": statistics.median(warm), "warm_cache_s_all": warm, "runs": runs}


def _print_compile(c: dict[str, Any]) -> None:
    if not c["numba"]:
        print("compiled path: numba is not installed")
        return
    print(f"compiled path, the planner's construction in a fresh process: "
          f"{c['cold_cache_s']:.2f} s with an empty numba cache (compiling), "
          f"{c['warm_cache_s']:.2f} s with it filled (median of {c['runs']})")


# --------------------------------------------------------------------------- report
def _share(x: float | None) -> str:
    return "-" if x is None else f"{x:.1%}"


def _print_recovery(rec: dict[str, Any]) -> None:
    w = rec["workload"]
    print(f"recovery: {w['slips']} detected slips (mean shift {w['mean_shift_mm']:.0f} mm), "
          f"k={w['k']} + pre-slip, r={w['radius_rad']} rad, {w['budget_per_attempt_s'] * 1e3:.0f}"
          f" ms per attempt")
    head = (f"{'planner':15s} {'slips':>5s} {'success':>8s} {'<=50ms':>7s} {'median':>8s} "
            f"{'p95':>8s} {'attempts':>8s} {'states':>8s} {'valid@step':>10s} {'straight':>8s}")
    print(head)
    for name, r in rec["planners"].items():
        print(f"{name:15s} {r['slips']:5d} {r['success_rate']:8.1%} "
              f"{r['success_within_total_budget']:7.1%} {r['median_ms']:6.2f}ms "
              f"{r['p95_ms']:6.2f}ms {r['mean_attempts']:8.2f} "
              f"{r['mean_states_checked']:8.0f} {_share(r['paths_valid_at_check_step']):>10s} "
              f"{_share(r['straight_segment_answers']):>8s}")
    print(f"hexrun's checks: {rec['kernels']} (hexrun_numpy: the numpy path)")
    print(f"median plan time, plain OMPL / hexrun_numpy: "
          f"{rec['median_ratio_plain_over_hexrun_numpy']:.1f}x")
    print(f"median plan time, plain OMPL / hexrun: {rec['median_ratio_plain_over_hexrun']:.1f}x"
          f" (plain / hexrun_rrt: {rec['median_ratio_plain_over_hexrun_rrt']:.1f}x; plain at "
          f"check_step / hexrun_rrt: {rec['median_ratio_plain_fine_over_hexrun_rrt']:.1f}x)")
    print("targets: success >= 99 %, median <= 5 ms; paper: 110 ms mean on a Pandaboard")
    for what, t in rec["validity_call_us"].items():
        print(f"validity rule, {what}: {t['median_us']:.0f} us per call")


def _print_import(imp: dict[str, Any]) -> None:
    print(f"import hexrun {imp['import_hexrun_s'] * 1e3:.0f} ms, then hexrun.recovery "
          f"{imp['import_hexrun_recovery_s'] * 1e3:.0f} ms; workstation modules: "
          f"{', '.join(imp['workstation_modules_imported']) or 'none'}; also loaded: "
          f"{', '.join(imp['heavy_modules_imported_by_hexrun']) or 'none'}")
    print(f"artefact load {imp['load_s'] * 1e3:.0f} ms (median of {imp['runs']} processes); "
          f"RSS {imp['rss_before_load_mb']:.0f} MB before, {imp['rss_after_load_mb']:.0f} MB "
          f"after load, {imp['rss_with_planner_mb']:.0f} MB with a planner")
    rows = [("now", imp)] + ([(f"before ({imp['before']['revision']})", imp["before"])]
                             if "before" in imp else [])
    for name, r in rows:
        compiled = r.get("robot_rss_with_compiled_planner_mb")
        peak = r.get("robot_peak_rss_load_mb")
        print(f"the robot's load (forest=False), {name}: {r['robot_load_s'] * 1e3:.0f} ms; RSS "
              f"{r['robot_rss_after_load_mb']:.0f} MB after load"
              + (f" (peak {peak:.0f} MB)" if peak else "")
              + f", {r['robot_rss_with_planner_mb']:.0f} MB with a planner (numpy path), "
              + (f"{compiled:.0f} MB with the compiled path" if compiled
                 else "numba not installed"))
        stab, stab_c = (r.get(f"robot_rss_with_{k}stabiliser_mb") for k in ("", "compiled_"))
        if stab:
            print(f"  with a Stabiliser (default config): {stab:.0f} MB numpy path"
                  + (f", {stab_c:.0f} MB compiled path" if stab_c else ""))
    for key, ratio in imp.get("now_over_before", {}).items():
        print(f"  now / before, {key}: {ratio:.2f}")


def bench_stable_tick(artefact: str | Path = DEFAULT_ARTEFACT, *, seconds: float = 60.0
                      ) -> dict[str, Any]:
    """The stabiliser's calls while walking the cycle (35 Hz joints, 100 Hz IMU), one core.

    The joint call is the stable tick: sample checks, detection and one Algorithm 1 step
    (KD-tree radius query, random selection, ring-buffer append). Reports median, p99 and
    the maximum of each call kind [us]. On each path two stabilisers take the same samples
    in turn, one judging relative to the motion (the default) and one against the paper's
    fixed cuboids (``motion_relative = false``), so that a change of load falls on both.
    """
    from hexrun.kernels import numba_available

    paths = ["compiled", "numpy"] if numba_available() else ["numpy"]
    runs = {k: _walk_tick(artefact, seconds, k) for k in paths}
    first = runs[paths[0]]
    keys = ("stable_tick_us", "imu_call_us")
    return {**first["motion"], "kernels": paths[0],
            "other_paths": {k: {name: r["motion"][name] for name in keys}
                            for k, r in runs.items() if k != paths[0]},
            "fixed_cuboids": {k: {name: r["fixed"][name] for name in keys}
                              for k, r in runs.items()},
            "motion_relative_cost": {k: r["motion"]["stable_tick_us"]["median"]
                                     / r["fixed"]["stable_tick_us"]["median"]
                                     for k, r in runs.items()}}


def _walk_tick(artefact: str | Path, seconds: float, kernels: str) -> dict[str, Any]:
    from dataclasses import replace

    from hexrun import Stabiliser, load, load_runtime_config
    from hexrun.cycle import cycle_sample_dt

    cache = load(artefact)
    config = replace(load_runtime_config(DEFAULT_CONFIG), kernels=kernels)
    stabs = {"motion": Stabiliser(cache, config),
             "fixed": Stabiliser(cache, replace(config, motion_relative=False))}
    rng = np.random.default_rng(0)
    n = len(cache.cycle_q)
    dt = cycle_sample_dt(cache.cycle_time, cache.cycle_period) or 1.0 / n  # the gait's pace
    joints_us: dict[str, list[float]] = {k: [] for k in stabs}
    imu_us: dict[str, list[float]] = {k: [] for k in stabs}
    kinds: dict[str, int] = {}
    t_imu = 0.0
    level = (1.0, 0.0, 0.0, 0.0)
    order = list(stabs.items())
    for i in range(int(seconds * 35)):
        t = (i + 1) / 35
        turn = order if i % 2 else order[::-1]  # neither always first
        while t_imu + 0.01 <= t:
            t_imu += 0.01
            for name, stab in turn:
                t0 = time.perf_counter()
                stab.on_imu(t_imu, level)
                imu_us[name].append((time.perf_counter() - t0) * 1e6)
        q = cache.cycle_q[round(t / dt) % n] + rng.normal(0.0, 0.002, cache.nq)
        for name, stab in turn:
            t0 = time.perf_counter()
            d = stab.on_joints(t, q)
            joints_us[name].append((time.perf_counter() - t0) * 1e6)
            if name == "motion":
                kinds[d.kind.value] = kinds.get(d.kind.value, 0) + 1
    out = {}
    for name, stab in stabs.items():
        stab.close()
        warm_j, warm_i = joints_us[name][35:], imu_us[name][100:]
        out[name] = {
            "calls": {"joints": len(joints_us[name]), "imu": len(imu_us[name])},
            "decisions": kinds,
            "stable_tick_us": {"median": float(np.median(warm_j)), "p99": _pct(warm_j, 99),
                               "max": float(np.max(warm_j))},
            "imu_call_us": {"median": float(np.median(warm_i)), "p99": _pct(warm_i, 99),
                            "max": float(np.max(warm_i))},
            "targets_us": {"median": 50.0, "p99": 250.0},
            "list_sets": len(stab.stable_list),
        }
    return out


def _print_tick(tick: dict[str, Any]) -> None:
    s, m = tick["stable_tick_us"], tick["imu_call_us"]
    print(f"stable tick (joints: checks + detection + Algorithm 1): median {s['median']:.1f} us, "
          f"p99 {s['p99']:.1f} us, max {s['max']:.1f} us (targets median <= 50, p99 <= 250)")
    print(f"IMU call (checks + detection): median {m['median']:.1f} us, p99 {m['p99']:.1f} us, "
          f"max {m['max']:.1f} us; decisions {tick['decisions']} ({tick['kernels']} path; "
          f"joint / IMU {s['median'] / m['median']:.2f}x)")
    for path, f in tick.get("fixed_cuboids", {}).items():
        print(f"  {path} path, fixed cuboids (motion_relative false), the same samples in "
              f"turn: joint call median {f['stable_tick_us']['median']:.1f} us; relative to "
              f"the motion {tick['motion_relative_cost'][path]:.2f}x (issue 20: <= 1.2x)")
    for name, r in tick["other_paths"].items():
        js, im = r["stable_tick_us"], r["imu_call_us"]
        print(f"  {name} path: joint call median {js['median']:.1f} us, p99 {js['p99']:.1f} us;"
              f" IMU call median {im['median']:.1f} us; joint / IMU "
              f"{js['median'] / im['median']:.2f}x")


SECTIONS = {  # name: (measure, print)
    "stable_tick": (bench_stable_tick, _print_tick),
    "recover_call": (bench_recover_call, _print_recover_call),
    "recovery": (bench_recovery, _print_recovery),
    "import_load_memory": (bench_import_load_memory, _print_import),
    "compile": (bench_compile, _print_compile),
}
SLIPPED = ("recover_call", "recovery")  # the sections --slips applies to


def run_sections(artefact: str | Path, out: Path, only: list[str] | None = None,
                 slips: int | None = None) -> dict[str, Any]:
    t0 = time.perf_counter()
    names = only or list(SECTIONS)
    sections: dict[str, Any] = {}
    for name in names:
        measure = SECTIONS[name][0]
        kwargs = {"n_slips": slips} if slips is not None and name in SLIPPED else {}
        sections[name] = measure(artefact, **kwargs)
    for i, name in enumerate(names):
        if i:
            print()
        SECTIONS[name][1](sections[name])
    if only:  # some sections: the others in --out's runtime.json are kept, each section
        # carrying the machine it ran on
        for name in names:
            sections[name] = {**sections[name], "machine": machine()}
        path = write_json(out, "runtime.json", sections, merge=True)
        print(f"\nwrote {path}")
        return sections
    payload = {"machine": machine(), "artefact": str(artefact), **sections,
               "seconds": time.perf_counter() - t0}
    path = write_json(out, "runtime.json", payload)
    print(f"\nwrote {path}")
    return payload


def main_load(artefact: str | Path, out: Path, baseline: str | None = None) -> dict[str, Any]:
    """Only the import, load and memory section, for another artefact (e.g. a 10^6-point
    one), merged into ``runtime.json`` under ``import_load_memory_<points>`` (the default
    artefact's: under ``import_load_memory``, the full run's section)."""
    from hexrun.artefact.reader import load

    n = load(artefact).n_points
    section = {**bench_import_load_memory(artefact, baseline=baseline),
               "artefact": str(artefact), "n_points": n}
    _print_import(section)
    same = Path(artefact).resolve() == Path(DEFAULT_ARTEFACT).resolve()
    key = "import_load_memory" if same else f"import_load_memory_{n}"
    path = write_json(out, "runtime.json", {key: section}, merge=True)
    print(f"\nwrote {path} ({key})")
    return section


app = bench_app(__doc__)


@app.command()
def main(artefact: ArtefactArg = ARTEFACT,
         load: Annotated[bool, typer.Option(
             "--load", help="Only the import, load and memory of ARTEFACT, merged into the "
             "runtime.json in --out under import_load_memory_<points>.")] = False,
         baseline: Annotated[str | None, typer.Option(
             help="With --load: a git revision whose hexrun's robot load takes its turn in "
             "the same rounds (before / after).")] = None,
         only: Annotated[list[str] | None, typer.Option(
             metavar="SECTION",
             help=f"A section to run (repeatable; default all): {', '.join(SECTIONS)}; "
             "the other sections of the runtime.json in --out are kept.")]
         = None,
         slips: Annotated[int | None, typer.Option(
             help="Synthetic slips of recover_call and recovery (default 200 and 240).")]
         = None,
         out: OutOption = OUT) -> None:
    if load:
        main_load(artefact, out, baseline)
        return
    unknown = sorted(set(only or ()) - set(SECTIONS))
    if unknown:
        raise typer.BadParameter(f"{', '.join(unknown)}: the sections are "
                                 f"{', '.join(SECTIONS)}", param_hint="--only")
    run_sections(artefact, out, only, slips)


if __name__ == "__main__":
    app()
