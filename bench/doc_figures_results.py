"""The figures docs/results.md states, each declared once with its source: the plate protocol
(``docs/experiment/summary.json``, ``runs.csv``, ``plain.csv``), the scenario library
(``docs/experiment/library/NAME/``), the randomised protocol (``docs/experiment/randomised/``),
the Pandaboard-class run (``docs/experiment/pandaboard/``), the slope's plain walks
(``docs/experiment/slope-walks/``), the ablations (``bench/results/ablation_NAME.json``) and
the runtime's costs (``bench/results/runtime.json``, ``compute_cost.json``); its whole tables
come from ``bench/doc_figure_tables.py``. ``bench/doc_figures.py`` merges :data:`FIGURES`
into its own table."""

from __future__ import annotations

from collections.abc import Callable

from doc_figure_format import (
    Sources,
    col,
    cond,
    fmt,
    mean,
    minutes,
    missed,
    modelled_costs,
    pair,
    ran_on,
    ratio,
    rows,
    sigma,
)
from doc_figure_tables import (
    MAIN,
    PANDA,
    RANDOM,
    SCENARIOS,
    SLOPE_WALKS,
    STABILISED,
    TIMES,
    _ablation_library,
    _ablation_row,
    _ablation_table,
    _compute_scale_rows,
    _early,
    _early_noise,
    _library_table,
    _library_targets,
    _no_onset,
    _random_by_scenario,
    _random_counts,
    _random_table,
    _still_going,
    _summary_table,
    _targets_table,
    lib,
)


def _targets(s: Sources, src: str) -> str:
    t = s[src]["targets"]
    return f"{len(t) - len(missed(t))} of {len(t)}; missed: {', '.join(missed(t)) or 'none'}"


def _random_intro(s: Sources) -> str:
    p = s[RANDOM]["protocol"]
    return (f"{p['n']} slips (seed {p['seed']}) drawn from {', '.join(p['scenarios'])} ("
            + ", ".join(f"{k} {v}" for k, v in _random_counts(s).items())
            + f"), each under {len(p['conditions'])} conditions; wall time "
            f"{s[RANDOM]['wall_s']:.0f} s on {p['jobs']} process(es)")


def _rd(s: Sources, c_name: str, key: str, unit: str = "°") -> str:
    """A median of the randomised protocol."""
    return fmt(s[RANDOM]["conditions"][c_name][f"{key}_p50"], unit)


def _rd_ratio(s: Sources) -> str:
    d = s[RANDOM]["conditions"]
    return (f"{ratio(d['none']['sigma_roll_deg_p50'] / d['both']['sigma_roll_deg_p50'])} / "
            f"{ratio(d['none']['sigma_pitch_deg_p50'] / d['both']['sigma_pitch_deg_p50'])}")


def _per_leg_trec(s: Sources) -> str:
    """The range over legs of the mean t_rec under both (runs with a detection)."""
    legs = s[MAIN]["legs"]
    per_leg = [mean([float(r["t_rec_s"]) for r in rows(s, "experiment/runs.csv", leg=leg,
                                                         condition="both")
                     if int(r["recoveries"]) > 0]) for leg in legs]
    return f"{min(per_leg):.2f}-{max(per_leg):.2f} s"


def _fig9(s: Sources, c_name: str, key: str, unit: str = "°", digits: int = 1) -> str:
    """Fig. 9's run: the front-left leg's trial 0."""
    (r,) = rows(s, "experiment/runs.csv", leg="lf", condition=c_name, trial="0")
    return fmt(r[key], unit, digits)


def _fig9_detect(s: Sources, c_name: str) -> str:
    """When Fig. 9's run detected the slip, after the onset."""
    (r,) = rows(s, "experiment/runs.csv", leg="lf", condition=c_name, trial="0")
    return fmt(r["t_detect_s"], " s")


def _fig9_peak(s: Sources, c_name: str) -> str:
    (r,) = rows(s, "experiment/runs.csv", leg="lf", condition=c_name, trial="0")
    return fmt(max(float(r["peak_roll_deg"]), float(r["peak_pitch_deg"])), "°", 1)


def _panda_cost(s: Sources, key: str) -> float:
    """A call's modelled cost on the Pandaboard-class computer [ms]."""
    c = s[PANDA]["timing"]["compute"]
    return c[key] * c["scale"] * 1e3


def _plain_counts(s: Sources, src: str) -> str:
    by = {r["condition"]: int(r["false_detections"]) for r in s[src]}
    return " | ".join(str(by[c]) for c in STABILISED)


def _library_plain(s: Sources) -> str:
    total = {c: sum(int(r["false_detections"]) for name in SCENARIOS
                    for r in rows(s, f"{lib(name)}/plain.csv", condition=c)) for c in STABILISED}
    return " | ".join(str(total[c]) for c in STABILISED)


def _walk(s: Sources, src: str) -> str:
    return f"{max(float(r['walk_s']) for r in s[src]):.0f} s"


def _plain_minutes(s: Sources) -> str:
    srcs = ["experiment/plain.csv", f"{SLOPE_WALKS}/plain.csv"]
    srcs += [f"{lib(n)}/plain.csv" for n in SCENARIOS]
    return minutes(sum(float(r["walk_s"]) for src in srcs for r in s[src]))


def _ab(s: Sources, stem: str, variant: str, key: str, unit: str = "°", digits: int = 2,
        c_name: str = "both") -> str:
    return fmt(_ablation_row(s, stem, variant, c_name)[key], unit, digits)


_HEXRUN, _NO_TRACKER = "hexrun (every extension)", "without early detection (tracker off)"
_PAPER = "the paper's method (none of them)"
_NEAREST = "without the step-out resume (nearest phase)"
_ALG2 = "without the central order (Algorithm 2's)"


def _tracker_factor(s: Sources) -> str:
    a, b = _ablation_row(s, "ablation_plate", _NO_TRACKER), _ablation_row(s, "ablation_plate",
                                                                         _HEXRUN)
    return (f"{ratio(a['sigma_roll_deg'] / b['sigma_roll_deg'])} / "
            f"{ratio(a['sigma_pitch_deg'] / b['sigma_pitch_deg'])}")


def _paper_method_ratio(s: Sources) -> str:
    r, none = _ablation_row(s, "ablation_plate", _PAPER), cond(s, MAIN, "none")
    return (f"{ratio(none['sigma_roll_deg'] / r['sigma_roll_deg'])} / "
            f"{ratio(none['sigma_pitch_deg'] / r['sigma_pitch_deg'])}")


def _m(src: str, c_name: str, key: str, unit: str = "°", digits: int = 2) -> Callable[
        [Sources], str]:
    return lambda s: col(s, src, c_name, key, unit, digits)


def _sig(src: str, c_name: str) -> Callable[[Sources], str]:
    return lambda s: sigma(s, src, c_name)


def _random_combo(s: Sources) -> str:
    """Whether both + PID has the lowest median sigma (each axis) and rms tilt, in words."""
    c = s[RANDOM]["conditions"]

    def best(key: str) -> bool:
        return all(c["both+pid"][f"{key}_p50"] <= v[f"{key}_p50"] for v in c.values())

    on_sigma = best("sigma_roll_deg") and best("sigma_pitch_deg")
    on_rms = best("rms_tilt_deg")
    words = {(True, True): "best on sigma and on rms tilt", (True, False):
             "best on sigma, not on rms tilt", (False, True): "best on rms tilt, not on sigma",
             (False, False): "best on neither sigma nor rms tilt"}[on_sigma, on_rms]
    return (f"both + PID {words} ({c['both+pid']['rms_tilt_deg_p50']:.2f}° against the PID's "
            f"{c['pid']['rms_tilt_deg_p50']:.2f}°) ({'yes' if on_sigma and on_rms else 'no'})")


COURSE = "experiment/course"


def _course_table(s: Sources) -> str:
    """The course protocol per condition: its slips (on their own plate, detected in their
    window, median travel at detection), sigma and its false detections (plain walk and slip
    runs, terminal ones, how far the plain walk got)."""
    c = s[COURSE]
    head = ("| condition | slips on their plate / detected | detection travel (median) | "
            "sigma roll / pitch | false detections (plain walk + slip runs) | terminal | "
            "plain walk reached |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n")
    lines = []
    for name in c["conditions_run"]:
        a, f = c["slips"][name]["all"], c["false_detections"][name]
        travel = a.get("detect_travel_mm")
        reached = c["course_reached_s"].get(name)
        lines.append(
            f"| {name} | {a['on_own_plate']} / {a['detected']} of {a['runs']} | "
            f"{'-' if travel is None else f'{travel:.0f} mm'} | "
            f"{a['sigma_roll_deg']:.2f}° / {a['sigma_pitch_deg']:.2f}° | {f['plain']} + "
            f"{f['slip_runs']} | {f.get('gave_up', 0)} | "
            f"{'-' if reached is None else minutes(reached)} of "
            f"{minutes(c['plain_walk_s'].get(name, 0.0)) if name in c['plain_walk_s'] else '-'}"
            " |")
    return "\n" + head + "\n".join(lines) + "\n\n"


FIGURES: dict[str, Callable[[Sources], str]] = {
    "results.course_table": _course_table,
    "results.course_wave": lambda s: str(s[COURSE]["false_detections"]["both"]["by_gait"]
                                         .get("wave", 0)),
    "results.course_both_false": lambda s: str(s[COURSE]["false_detections"]["both"]["total"]),
    # section 1: the plate's full protocol
    "results.plate_design": lambda s: (
        f"{len(s[MAIN]['legs'])} legs {TIMES} {s[MAIN]['trials']} trials {TIMES} "
        f"{len(s[MAIN]['conditions_run'])} conditions"),
    "results.plate_table": lambda s: _summary_table(s, MAIN),
    "results.plate_targets": lambda s: _targets(s, MAIN),
    "results.plate_trec": _m(MAIN, "both", "t_rec_s", " s"),
    "results.plate_trec_legs": _per_leg_trec,
    "results.plate_both_pid_rms": _m(MAIN, "both+pid", "rms_tilt_deg"),
    "results.plate_both_rms": _m(MAIN, "both", "rms_tilt_deg"),
    "results.plate_pid_rms": _m(MAIN, "pid", "rms_tilt_deg"),
    "results.plate_both_pid_peak_pitch": _m(MAIN, "both+pid", "peak_pitch_deg"),
    "results.plate_both_peak_pitch": _m(MAIN, "both", "peak_pitch_deg"),
    "results.plate_none_sigma": _sig(MAIN, "none"),
    "results.plate_none_peak_pitch": _m(MAIN, "none", "peak_pitch_deg", "°", 1),
    "results.plate_none_topples": lambda s: str(cond(s, MAIN, "none")["topples"]),
    "results.plate_both_sigma": _sig(MAIN, "both"),
    "results.plate_travel": _m(MAIN, "both", "detect_travel_mm", " mm", 0),
    "results.fig9_none_pitch": lambda s: _fig9(s, "none", "peak_pitch_deg"),
    "results.fig9_pid_peak": lambda s: _fig9_peak(s, "pid"),
    "results.fig9_detect": lambda s: _fig9_detect(s, "both"),
    "results.fig9_orientation_detect": lambda s: _fig9_detect(s, "orientation"),
    "results.fig9_both_peak": lambda s: _fig9_peak(s, "both"),
    "results.fig9_both_pid_peak": lambda s: _fig9_peak(s, "both+pid"),
    # section 2: the library
    "results.library_design": lambda s: (
        f"{len(s[lib('plate')]['legs'])} legs {TIMES} {s[lib('plate')]['trials']} trials, "
        f"{max(s[lib('plate')]['plain_walk_s'].values()):.0f} s"),
    "results.library_table": _library_table,
    "results.library_targets": _library_targets,
    "results.hole_travel": _m(lib("hole"), "both", "detect_travel_mm", " mm", 0),
    "results.hole_paths": _m(lib("hole"), "both", "executed_per_recovery", "", 1),
    "results.push_travel": _m(lib("push"), "both", "detect_travel_mm", " mm", 0),
    "results.push_paths": _m(lib("push"), "both", "executed_per_recovery", "", 1),
    "results.push_calls": _m(lib("push"), "both", "attempts_per_recovery", "", 0),
    "results.push_trec": _m(lib("push"), "both", "t_rec_s", " s", 1),
    "results.push_rms": lambda s: (f"rms {col(s, lib('push'), 'both', 'rms_tilt_deg')} against "
                                   f"{col(s, lib('push'), 'none', 'rms_tilt_deg')}"),
    "results.push_pid_rms": _m(lib("push"), "pid", "rms_tilt_deg"),
    "results.slope_sigma": lambda s: (f"sigma {sigma(s, lib('slope'), 'both')} against "
                                      f"{sigma(s, lib('slope'), 'none')}"),
    "results.slope_pid_rms": _m(lib("slope"), "pid", "rms_tilt_deg"),
    "results.slope_paths": _m(lib("slope"), "both", "executed_per_recovery", "", 1),
    "results.slope_both_rms": _m(lib("slope"), "both", "rms_tilt_deg"),
    "results.slope_both_pid_rms": _m(lib("slope"), "both+pid", "rms_tilt_deg"),
    "results.ice_trec": _m(lib("ice"), "both", "t_rec_s", " s"),
    "results.ice_pitch_ratio": lambda s: ratio(cond(s, lib("ice"), "none")["sigma_pitch_deg"]
                                               / cond(s, lib("ice"), "both")["sigma_pitch_deg"]),
    "results.ice_none_pitch": _m(lib("ice"), "none", "sigma_pitch_deg"),
    "results.ice_both_pitch": _m(lib("ice"), "both", "sigma_pitch_deg"),
    "results.ice_pid_pitch": _m(lib("ice"), "pid", "sigma_pitch_deg"),
    # section 3: the randomised protocol
    "results.random_intro": _random_intro,
    "results.random_table": _random_table,
    "results.random_by_scenario": _random_by_scenario,
    "results.random_n": lambda s: str(s[RANDOM]["protocol"]["n"]),
    "results.random_seed": lambda s: str(s[RANDOM]["protocol"]["seed"]),
    "results.random_wall": lambda s: f"{s[RANDOM]['wall_s']:.0f} s",
    "results.random_jobs": lambda s: str(s[RANDOM]["protocol"]["jobs"]),
    "results.random_both_sigma": lambda s: (f"{_rd(s, 'both', 'sigma_roll_deg')} / "
                                            f"{_rd(s, 'both', 'sigma_pitch_deg')}"),
    "results.random_none_sigma": lambda s: (f"{_rd(s, 'none', 'sigma_roll_deg')} / "
                                            f"{_rd(s, 'none', 'sigma_pitch_deg')}"),
    "results.random_pid_sigma": lambda s: (f"{_rd(s, 'pid', 'sigma_roll_deg')} / "
                                           f"{_rd(s, 'pid', 'sigma_pitch_deg')}"),
    "results.random_ratio": _rd_ratio,
    "results.random_rms": lambda s: (f"{_rd(s, 'both', 'rms_tilt_deg')} against "
                                     f"{_rd(s, 'pid', 'rms_tilt_deg')}"),
    "results.random_both_pid_rms": lambda s: _rd(s, "both+pid", "rms_tilt_deg"),
    "results.random_travel": lambda s: fmt(
        s[RANDOM]["conditions"]["both"]["detect_travel_mm_p50"], " mm", 0),
    "results.random_trec": lambda s: _rd(s, "both", "t_rec_s", " s"),
    "results.random_no_onset": lambda s: (
        f"{_no_onset(s, condition='both')} runs under both, "
        f"{_no_onset(s, condition='both+pid')} under both + PID, "
        f"{_no_onset(s, condition='pid')} under the PID, "
        f"{_no_onset(s, condition='none') or 'none'} without stabilisation"),
    "results.random_combo": lambda s: _random_combo(s),
    "results.random_early": lambda s: (
        f"{_early(s, condition='both')} runs under both, "
        f"{_early(s, condition='both+pid')} under both + PID"),
    "results.random_early_noise": _early_noise,
    "results.random_early_slope": lambda s: (
        f"{_early(s, condition='both', scenario='slope')} and "
        f"{_early(s, condition='both+pid', scenario='slope')}"),
    "results.random_going": lambda s: (f"{_still_going(s, condition='both')} runs under both, "
                                       f"{_still_going(s, condition='both+pid')} under both + "
                                       "PID"),
    "results.random_going_slope": lambda s: (
        f"{_still_going(s, condition='both', scenario='slope')} and "
        f"{_still_going(s, condition='both+pid', scenario='slope')}"),
    "results.random_going_push": lambda s: (
        f"{_still_going(s, condition='both', scenario='push')} and "
        f"{_still_going(s, condition='both+pid', scenario='push')}"),
    "results.random_going_both": lambda s: str(_still_going(s, condition="both")),
    # section 4: the Pandaboard-class computer
    "results.panda_scale": lambda s: f"{s[PANDA]['timing']['compute']['scale']:.0f}",
    "results.panda_walk": lambda s: f"{max(s[PANDA]['plain_walk_s'].values()):.0f} s",
    "results.panda_table": lambda s: _summary_table(s, PANDA),
    "results.panda_targets": lambda s: _targets(s, PANDA),
    "results.panda_joint_call": lambda s: f"{_panda_cost(s, 'joint_call'):.1f} ms",
    "results.panda_attempt": lambda s: (f"{_panda_cost(s, 'attempt'):.0f} ms plus "
                                        f"{_panda_cost(s, 'per_state'):.2f} ms"),
    "results.compute_scales": _compute_scale_rows,
    "results.recover_target": lambda s: (
        f"{s['runtime']['recover_call']['targets_ms']['median']:.0f} ms"),
    "results.recover_median": lambda s: (
        f"{s['runtime']['recover_call']['calls']['straight segment first']['median_ms']:.0f} ms "
        f"({ran_on(s, 'runtime')})"),
    "results.state_us": lambda s: (f"{modelled_costs(s)['state_us']:.1f} µs per state "
                                   f"({ran_on(s, 'compute_cost')})"),
    # section 5: plain-floor walks
    "results.plain_level_walk": lambda s: _walk(s, "experiment/plain.csv"),
    "results.plain_level": lambda s: _plain_counts(s, "experiment/plain.csv"),
    "results.plain_slope_walk": lambda s: _walk(s, f"{SLOPE_WALKS}/plain.csv"),
    "results.plain_slope": lambda s: _plain_counts(s, f"{SLOPE_WALKS}/plain.csv"),
    "results.plain_library_walk": lambda s: _walk(s, f"{lib('plate')}/plain.csv"),
    "results.plain_library": _library_plain,
    "results.plain_minutes": _plain_minutes,
    "results.slope_usage": lambda s: (
        f"{max(float(r['constraint_usage']) for r in s[f'{SLOPE_WALKS}/plain.csv']):.2f}"),
    # section 6: the ablation
    "results.ablation_plate_source": lambda s: ran_on(s, "ablation_plate"),
    "results.ablation_table": _ablation_table,
    "results.ablation_library": _ablation_library,
    "results.ablation_library_machine": lambda s: "; ".join(
        ran_on(s, f"ablation_{n}") for n in SCENARIOS[1:]),
    "results.no_tracker_travel": lambda s: _ab(s, "ablation_plate", _NO_TRACKER,
                                               "detect_travel_mm", " mm", 0),
    "results.no_tracker_factor": _tracker_factor,
    "results.no_tracker_paths": lambda s: _ab(s, "ablation_plate", _NO_TRACKER,
                                              "executed_per_recovery", "", 1),
    "results.alg2_rms": lambda s: (f"rms {_ab(s, 'ablation_plate', _ALG2, 'rms_tilt_deg')} "
                                   f"against {_ab(s, 'ablation_plate', _HEXRUN, 'rms_tilt_deg')}"),
    "results.nearest_peak": lambda s: (
        f"{_ab(s, 'ablation_plate', _HEXRUN, 'peak_pitch_deg')} against "
        f"{_ab(s, 'ablation_plate', _NEAREST, 'peak_pitch_deg')}"),
    "results.straight_ms": lambda s: (
        f"median {s['runtime']['recovery']['planners']['hexrun']['median_ms']:.1f} ms against "
        f"{s['runtime']['recovery']['planners']['hexrun_rrt']['median_ms']:.1f} ms per recovery, "
        f"{ran_on(s, 'runtime')}"),
    "results.paper_method_sigma": lambda s: pair(
        _ablation_row(s, "ablation_plate", _PAPER)["sigma_roll_deg"],
        _ablation_row(s, "ablation_plate", _PAPER)["sigma_pitch_deg"]),
    "results.paper_method_ratio": _paper_method_ratio,
    "results.ice_no_tracker_paths": lambda s: _ab(s, "ablation_ice", _NO_TRACKER,
                                                  "executed_per_recovery", "", 1),
    "results.slope_alg2_rms": lambda s: (
        f"rms {_ab(s, 'ablation_slope', _ALG2, 'rms_tilt_deg')} against "
        f"{_ab(s, 'ablation_slope', _HEXRUN, 'rms_tilt_deg')}"),
    # section 7: the targets
    "results.targets_table": _targets_table,
    "results.random_below_pid": lambda s: (
        f"{_rd(s, 'both', 'sigma_roll_deg')} / {_rd(s, 'both', 'sigma_pitch_deg')} against "
        f"{_rd(s, 'pid', 'sigma_roll_deg')} / {_rd(s, 'pid', 'sigma_pitch_deg')}"),
    "results.slope_walk_fd": lambda s: (
        f"{max(float(r['walk_s']) for r in s[f'{SLOPE_WALKS}/plain.csv']):.0f} s of plain "
        f"walking per condition: {sum(s[SLOPE_WALKS]['false_detections'].values())} false "
        "detections"),
}

