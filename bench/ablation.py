"""What each extension of the stabiliser is worth: the ablation table of issue 11.

Condition ``both`` (and ``both+pid`` for the full set) on a scenario of the library, every leg,
with each of hexrun's extensions and deviations switched off in turn (docs/runtime.md):
early detection by the cycle tracker, the central candidate order (and the slipped foot's
lift in it), the step-out resume, and the straight segment before RRT-Connect; plus the
paper's method with none of them. The trials are the experiment's (protocol seed 1):
``--stream reported`` (the default) runs the reported protocol's slips, ``--stream tuning``
slips of the tuning stream, where parameters are chosen (hexsim.experiment.scenario.draws).

Run::

    python bench/ablation.py [CONFIG ARTEFACT]     # plate, trials 0-2 (about 4 min)
    python bench/ablation.py --scenario hole --stream tuning

It writes ``ablation_SCENARIO.json`` into ``--out`` (default ``artifacts/bench/``) and prints
a markdown table.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Annotated, Any

import typer
from _common import (
    ARTEFACT,
    CONFIG,
    OUT,
    ArtefactArg,
    ConfigArg,
    OutOption,
    bench_app,
    machine,
    write_json,
)

from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.model.robot import build_robot
from hexsim.experiment import setup_for, world_from_config
from hexsim.experiment.analysis.metrics import mean_finite, median_finite
from hexsim.experiment.run.protocol import run_trials
from hexsim.experiment.scenario.draws import draw_trial

VARIANTS: list[tuple[str, dict[str, Any]]] = [
    ("hexrun (every extension)", {}),
    ("without early detection (tracker off)", {"track_detection": False}),
    ("without the central order (Algorithm 2's)", {"candidate_order": "paper"}),
    ("central order, slipped foot not raised", {"recovery_lift": 0.0}),
    ("without the step-out resume (nearest phase)", {"resume_phase": "nearest"}),
    ("without the straight segment (RRT-Connect only)", {"straight_line_first": False}),
    ("the paper's method (none of them)", {
        "track_detection": False, "candidate_order": "paper", "resume_phase": "nearest",
        "straight_line_first": False}),
]
"""Each row's ``[runtime]`` changes."""
KEYS = ("sigma_roll_deg", "sigma_pitch_deg", "peak_roll_deg", "peak_pitch_deg",
        "rms_tilt_deg", "t_rec_s", "executed_per_recovery", "attempts_per_recovery",
        "tilt_at_resume_deg")


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG, artefact: ArtefactArg = ARTEFACT,
         scenario: Annotated[str, typer.Option(help="A scenario of the library.")] = "plate",
         trials_: Annotated[str, typer.Option("--trials",
                                              help="Comma-separated trial numbers.")] = "0,1,2",
         conditions_: Annotated[str, typer.Option("--conditions",
                                                  help="E.g. both,both+pid.")] = "both",
         jobs: Annotated[int, typer.Option(help="Worker processes.")] = 2,
         stream: Annotated[str, typer.Option(help="reported or tuning.")] = "reported",
         out: OutOption = OUT) -> None:
    trials = [int(t) for t in trials_.split(",")]
    conditions = conditions_.split(",")
    config = load_config(config_path)
    world = world_from_config(config)
    base = setup_for(config, build_robot(config), load(artefact),
                     scenario=world.scenario(scenario)).with_footholds()
    rows: list[dict[str, Any]] = []
    setups = [replace(base, config=replace(config, runtime=replace(config.runtime, **changes)))
              for _, changes in VARIANTS]
    stride = base.scale.stride
    legs = base.robot.model.leg_names
    runs = [(v, draw_trial(stream, 1, i, k, leg, c, stride, base.scenario))
            for v in range(len(VARIANTS)) for c in conditions for i, leg in enumerate(legs)
            for k in trials]
    outcomes, _ = run_trials(setups, runs, jobs)
    print("| variant | condition | sigma roll / pitch | peak roll / pitch | rms tilt | t_rec | "
          "executed / planning per slip | tilt at resume | detection travel (median) |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for v, (name, changes) in enumerate(VARIANTS):
        for c in conditions:
            got = [o.row for (w, t), o in zip(runs, outcomes, strict=True)
                   if w == v and t.condition == c]
            means = {k: mean_finite(float(r[k]) for r in got) for k in KEYS}
            travel = median_finite(float(r["detect_travel_mm"]) for r in got)
            rows.append({"variant": name, "runtime": changes, "condition": c, **means,
                         "detect_travel_mm": travel, "runs": len(got),
                         "topples": sum(int(r["toppled"]) for r in got)})
            m = means
            print(f"| {name} | {c} | {m['sigma_roll_deg']:.2f} / {m['sigma_pitch_deg']:.2f} | "
                  f"{m['peak_roll_deg']:.2f} / {m['peak_pitch_deg']:.2f} | "
                  f"{m['rms_tilt_deg']:.2f} | {m['t_rec_s']:.2f} s | "
                  f"{m['executed_per_recovery']:.2f} / {m['attempts_per_recovery']:.2f} | "
                  f"{m['tilt_at_resume_deg']:.2f} | {travel:.0f} mm |", flush=True)
    path = write_json(out, f"ablation_{scenario}.json", {
        "what": f"scenario {scenario}, {stream} trials {trials}, conditions {conditions}, every "
                "leg; means over runs (detection travel: median)",
        "machine": machine(), "rows": rows})
    print(f"-> {path}")


if __name__ == "__main__":
    app()
