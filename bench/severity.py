"""How severe is the unstabilised slip, against every uncertain parameter of the simulated world?

Issue 10, section 1: each uncertain physical parameter of the simulated robot (servo
compliance and torque, gear backlash, payload mass and its height, foot friction, rotor
inertia) and of the plate (friction, size) is swept alone around the default world of
``configs/phantomx_tripod.toml``, and the severity of the slip *without stabilisation*
(condition ``none``) is measured: sigma of roll and pitch over the metrics window (mean over
the 6 legs), the largest peak tilt, the topple rate, and the sway of a plain-floor walk.
No stabiliser runs here: the world is chosen on unstabilised runs only. A last group goes
beyond what the hardware admits (very weak servos, a heavy payload, a soft and loose
gearbox) to find where, if anywhere, the simulated slip reaches the paper's severity.

Run::

    python bench/severity.py [CONFIG]     # every sweep (about 6 min on 2 cores)
    python bench/severity.py --only backlash_deg

It writes ``severity.json`` and ``severity.png`` into ``--out`` (default ``artifacts/bench/``
for the default config, needed with another; the reference run's are
``bench/results/severity.json`` and ``docs/img/severity.png``).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from _common import CONFIG, OUT, RESULTS, ConfigArg, OutOption, bench_app, machine, write_json

from hexrun.config import load_config
from hexrun.model.robot import build_robot
from hexsim.experiment import Protocol, Setup, Trial, run_episode, world_from_config
from hexsim.experiment.analysis.metrics import angle_stats
from hexsim.experiment.run.protocol import run_protocol
from hexsim.experiment.scenario.placement import PLATE_LENGTH_STRIDES, PLATE_WIDTH_REACHES

PAPER_SIGMA = (3.27, 3.94)  # the paper's text, none: mean over legs [deg]
DEG = math.radians(1.0)

SWEEPS: dict[str, tuple[str, str, list[float]]] = {
    # name: (what it sets, its unit in the plot, values); "sim." sets SimConfig, "plate."
    # the plate scenario, scaled from the unit to SI in `_apply`
    "servo_compliance_deg": ("sim.compliance", "deg", [9.28, 18.56, 37.1]),
    "servo_torque_nm": ("sim.force_limit", "N m", [1.2, 1.5, 1.66, 1.8]),
    "backlash_deg": ("sim.backlash", "deg", [0.0, 0.5, 1.0, 2.0]),
    "payload_kg": ("sim.payload", "kg", [0.0, 0.3, 0.6, 1.0]),
    "payload_height_mm": ("sim.payload_pos", "mm", [-40.0, 0.0, 40.0, 80.0]),
    "foot_friction": ("sim.foot_friction", "-", [0.6, 0.8, 0.9, 1.0]),
    "armature_kg_m2": ("sim.armature", "kg m^2", [0.003, 0.006, 0.012]),
    "plate_friction": ("plate.friction", "-", [0.02, 0.05, 0.1, 0.2, 0.3]),
    "plate_size_scale": ("plate.size", "x", [0.75, 1.0, 1.5, 2.0]),
}
"""Each uncertain parameter's sweep (docs/experiments.md, the physics table, gives the
sources and why these ranges)."""
BEYOND: list[tuple[str, dict[str, float]]] = [
    ("weak servos 0.8 N m", {"sim.force_limit": 0.8}),
    ("weak servos 0.8 N m + 1 kg payload", {"sim.force_limit": 0.8, "sim.payload": 1.0}),
    ("soft servos 74 deg + 1 kg payload", {"sim.compliance": 74.2, "sim.payload": 1.0}),
    ("loose gears 4 deg + soft servos 37 deg", {"sim.backlash": 4.0, "sim.compliance": 37.1}),
    ("all of it: 0.8 N m, 74 deg, 4 deg play, 1.5 kg, plate x2",
     {"sim.force_limit": 0.8, "sim.compliance": 74.2, "sim.backlash": 4.0,
      "sim.payload": 1.5, "plate.size": 2.0}),
]
"""Points beyond what the hardware admits (the paper's robot walked; these barely would)."""
EVENTS: dict[str, tuple[str, str, list[float]]] = {
    # the other scenarios' own sizes, chosen here on unstabilised runs
    "push_speed_m_s": ("push", "impulse_per_kg", [0.25, 0.5, 0.75, 1.0]),
    "hole_depth_lifts": ("hole", "depth_per_lift", [0.5, 0.75, 1.0]),
    "ice_friction": ("ice", "friction", [0.02, 0.05, 0.2]),
    "slope_deg": ("slope", "slope_deg", [2.5, 5.0, 7.5]),
}
"""Each event's severity against its own size (push: the body's change of lateral speed;
hole: depth in swing lifts)."""


def _apply(setup: Setup, changes: dict[str, float]) -> Setup:
    """The setup with ``changes`` (keys as in :data:`SWEEPS`, values in the sweep's unit)."""
    sim, plate = setup.sim, setup.scenario
    for key, v in changes.items():
        part, name = key.split(".")
        if part == "sim":
            if name in ("compliance", "backlash"):
                sim = replace(sim, **{name: v * DEG})
            elif name == "payload_pos":
                sim = replace(sim, payload=sim.payload or 0.3, payload_pos=(0.0, 0.0, v / 1000))
            else:
                sim = replace(sim, **{name: v})
        elif name == "size":
            scale = setup.scale
            assert scale is not None
            plate = replace(plate, size=(v * PLATE_LENGTH_STRIDES * scale.stride,
                                         v * PLATE_WIDTH_REACHES * scale.reach))
        else:
            plate = replace(plate, **{name: v})
    return replace(setup, sim=sim, scenario=plate)


def measure(setup: Setup, changes: dict[str, float]) -> dict[str, Any]:
    """Severity of the unstabilised slip under ``changes``: means over the 6 legs."""
    t0 = time.perf_counter()
    s = _apply(setup, changes)
    s = s.with_footholds()  # the world changed: where the feet land may too
    protocol = Protocol(legs=s.robot.model.leg_names, trials=1, conditions=("none",),
                        plain_walk=False, scenario=s.scenario, timing=s.timing)
    rows = run_protocol(s, protocol).slip_rows
    plain = run_episode(s, Trial(None, "none", seed=0), duration_s=6.0)
    sway = angle_stats(plain.truth, plain.t_walk + 1.5, 4.5)
    out = {
        "changes": changes,
        "sigma_roll_deg": float(np.mean([r["sigma_roll_deg"] for r in rows])),
        "sigma_pitch_deg": float(np.mean([r["sigma_pitch_deg"] for r in rows])),
        "peak_tilt_deg": float(max(max(r["peak_roll_deg"], r["peak_pitch_deg"]) for r in rows)),
        "topple_rate": float(np.mean([float(r["toppled"]) for r in rows])),
        "slip_mm": float(np.mean([r["slip_m"] for r in rows]) * 1000),
        "no_onset": int(sum(not math.isfinite(r["t_onset_s"]) for r in rows)),
        "plain_sway_deg": [sway.sigma_roll, sway.sigma_pitch],
        "wall_s": time.perf_counter() - t0,
    }
    print(f"  {changes!s:70s} sigma {out['sigma_roll_deg']:.2f}/{out['sigma_pitch_deg']:.2f}"
          f"  peak {out['peak_tilt_deg']:.1f}  topples {out['topple_rate']:.2f}  slide "
          f"{out['slip_mm']:.0f} mm  sway {sway.sigma_roll:.2f}/{sway.sigma_pitch:.2f}",
          flush=True)
    return out


def event_setup(setup: Setup, world: Any, kind: str, what: str, v: float) -> Setup:
    """The setup of scenario ``kind`` with its size ``what`` set to ``v``."""
    sc = world.scenario(kind)
    scale = setup.scale
    assert scale is not None
    if what == "impulse_per_kg":
        sc = replace(sc, impulse=v * scale.mass)
    elif what == "depth_per_lift":
        sc = replace(sc, depth=v * scale.lift)
    elif what == "slope_deg":
        sc = replace(sc, slope=v * DEG)
    else:
        sc = replace(sc, **{what: v})
    return replace(setup, scenario=sc)


def plot(results: dict[str, Any], path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results["sweeps"])
    cols = 3
    rows = -(-len(names) // cols)
    fig, axs = plt.subplots(rows, cols, figsize=(12, 3.0 * rows), squeeze=False)
    for ax, name in zip(axs.flat, names, strict=False):
        key, unit, _ = SWEEPS[name]
        pts = results["sweeps"][name]
        x = [p["changes"][key] for p in pts]
        ax.plot(x, [p["sigma_roll_deg"] for p in pts], "o-", color="tab:red", label="sigma roll")
        ax.plot(x, [p["sigma_pitch_deg"] for p in pts], "s-", color="tab:green",
                label="sigma pitch")
        ax.plot(x, [p["peak_tilt_deg"] / 4 for p in pts], "^:", color="0.4",
                label="peak tilt / 4")
        ax.plot(x, [4 * p["topple_rate"] for p in pts], "x--", color="k",
                label="topple rate x 4")
        for v, c in zip(PAPER_SIGMA, ("tab:red", "tab:green"), strict=True):
            ax.axhline(v, color=c, lw=0.8, ls="--", alpha=0.6)
        ax.axvline(results["default"][name], color="0.6", lw=0.8)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(unit, fontsize=8)
        ax.set_ylim(0, 5)
        ax.grid(alpha=0.3)
    for ax in list(axs.flat)[len(names):]:
        ax.axis("off")
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("Unstabilised slip (plate, 6 legs) against each uncertain parameter; "
                 "dashed: the paper's sigma (3.27 / 3.94 deg); grey line: the default world",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


app = bench_app(__doc__)


@app.command()
def main(config_path: ConfigArg = CONFIG,
         only: Annotated[list[str] | None, typer.Option(
             metavar="SWEEP", help="A sweep to run (repeatable; default all).")] = None,
         events: Annotated[bool, typer.Option(
             help="Only the other scenarios' sizes (push, hole, ice, slope), merged into the "
                  "severity.json in --out (else, on the default config, into a copy of the "
                  "reference run's).")]
         = False,
         out: OutOption = OUT) -> None:
    config = load_config(config_path)
    world = world_from_config(config)
    setup = Setup(config, build_robot(config), None, scenario=world.scenario("plate"),
                  timing=world.timing, sim=world.sim, sensors=world.sensors).with_footholds()
    default = {"servo_compliance_deg": world.sim.compliance / DEG,
               "servo_torque_nm": world.sim.force_limit or 1.8,
               "backlash_deg": world.sim.backlash / DEG,
               "payload_kg": world.sim.payload, "payload_height_mm": 0.0,
               "foot_friction": world.sim.foot_friction, "armature_kg_m2": world.sim.armature,
               "plate_friction": world.scenario("plate").friction, "plate_size_scale": 1.0}
    if events:
        import json

        path = out / "severity.json"
        if not path.exists() and config_path.resolve() == CONFIG.resolve():
            path = RESULTS / "severity.json"  # the default robot's reference run
        results = (json.loads(path.read_text(encoding="utf-8")) if path.exists()
                   else {"machine": machine()})  # another robot: its own events only
        results["events"] = {}
        for name, (kind, what, values) in EVENTS.items():
            print(name, flush=True)
            results["events"][name] = [
                {"value": v, **measure(event_setup(setup, world, kind, what, v), {})}
                for v in values]
        print(f"-> {write_json(out, 'severity.json', results)}")
        return
    results: dict[str, Any] = {"what": __doc__.split("\n\n")[1].replace("\n", " "),
                               "machine": machine(), "default": default, "sweeps": {},
                               "beyond": []}
    for name, (key, _, values) in SWEEPS.items():
        if only and name not in only:
            continue
        print(name, flush=True)
        results["sweeps"][name] = [measure(setup, {key: v}) for v in values]
    if not only:
        print("beyond the hardware", flush=True)
        results["beyond"] = [{"name": n, **measure(setup, c)} for n, c in BEYOND]
    path = write_json(out, "severity.json", results)
    if not only:
        plot(results, out / "severity.png")
    print(f"-> {path}")


if __name__ == "__main__":
    app()
