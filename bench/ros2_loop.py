"""The closed loop over ROS 2: plate trials with the stabiliser in its own process.

For each trial (plate scenario, condition both, one leg), the MuJoCo episode runs twice: with
hexrun's stabiliser in process (as ``hexcache experiment``), and with hexrun's ROS 2 node
started as a process and every sensor sample sent to it over Fast DDS
(``hexsim.ros2.remote.RemoteFactory``: lockstep, so the node takes the samples in order; the
executor's path-done reports on the node's ``path_done_topic``; the decisions take effect
under the same compute-time model; the node plans by its own wall clock, so both runs plan
with the cap lifted, ``NO_WALL_CAP_S``). It compares the detections (t_detect, within one joint
period), the recoveries (planning attempts, executed paths, t_rec), writes the live run's
streams as an MCAP bag with rosbags and replays it (``hexcache replay``'s function) against
the node's own event log, and reports the message-to-status latency over DDS (publishing a
sample to receiving its last status: median and p99, all calls and calls without planning).
Run it on a quiet machine::

    python bench/ros2_loop.py [CONFIG ARTEFACT] [--trials 3] [--leg lf] [--out FOLDER]

It writes ``ros2_loop.json`` (into ``artifacts/bench/`` by default).
"""

from __future__ import annotations

import json
import statistics
import time
from dataclasses import replace
from typing import Annotated, Any

import numpy as np
import typer
from _common import (
    ARTEFACT,
    CONFIG,
    NO_WALL_CAP_S,
    OUT,
    ArtefactArg,
    ConfigArg,
    OutOption,
    bench_app,
    machine,
    write_json,
)

from hexcache.bags.replay import ReplayOptions, replay_bag
from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.model.robot import build_robot
from hexsim.experiment import Protocol, run_episode, setup_for
from hexsim.io.bag import bag_name, write_run_bag
from hexsim.ros2.remote import RemoteFactory, WarmedFactory, close_all

app = bench_app(__doc__)


def _recoveries(ep: Any) -> list[dict[str, Any]]:
    return [{"t_detect": r.t_detect, "t_continue": r.t_continue,
             "planning_calls": r.planning_calls, "executed_paths": r.executed_paths}
            for r in ep.recoveries]


def _key(events: list[dict[str, Any]]) -> list[tuple[str, float]]:
    keep = ("detected", "attempt", "executed", "resumed", "gave_up")
    return [(e["event"], round(float(e["t"]), 6)) for e in events if e["event"] in keep]


def _p(values: list[float], q: float) -> float:
    return float(np.percentile(np.array(values), q)) if values else float("nan")


@app.command()
def main(config_path: ConfigArg = CONFIG, artefact: ArtefactArg = ARTEFACT,
         out_folder: OutOption = OUT,
         trials: Annotated[int, typer.Option(min=1, help="Trials 0 .. N-1.")] = 3,
         leg: Annotated[str, typer.Option(help="The leg on the plate (default: the "
                                          "config's first).")] = "") -> None:
    config = load_config(config_path)  # no cap: the node's clock is not the board's
    config = replace(config, runtime=replace(config.runtime, plan_budget=NO_WALL_CAP_S))
    setup = setup_for(config, build_robot(config), load(artefact)).with_footholds()
    leg = leg or config.robot.legs[0]
    period = 1.0 / setup.sensors.joint_rate
    work = out_folder / "ros2_loop"
    rows, all_lat, plain_lat = [], [], []
    protocol = Protocol(legs=(leg,), trials=trials, conditions=("both",), plain_walk=False)
    slips = protocol.runs(setup.scale.stride, setup.robot.model.leg_names,  # type: ignore
                          setup.placement_problem)  # the reported protocol's slips of this leg
    for k, trial in enumerate(slips):
        w0 = time.perf_counter()
        factory = RemoteFactory(artefact, config_path, work / f"trial{k}")
        try:
            live = run_episode(setup, trial, record_streams=True, make_stabiliser=factory)
        finally:
            close_all(factory)
        w1 = time.perf_counter()
        node = factory.made[-1]
        local = run_episode(setup, trial, make_stabiliser=WarmedFactory(node.warm))
        w2 = time.perf_counter()
        lat = node.link.latencies
        planned = {s["input_t"] for s in node.link.statuses if s.get("states_checked")}
        all_lat += lat
        plain_lat += [x for x, key in zip(lat, node.link.keys, strict=True)
                      if key not in planned]
        bag = write_run_bag(work / f"trial{k}" / bag_name("live", "mcap"), "mcap",
                            live.streams or [], setup.robot.model.joint_names)
        runtime = replace(config.runtime, seed=trial.seed)
        replay = replay_bag(setup.cache, runtime, bag, work / f"trial{k}" / "replay",
                            ReplayOptions(plot=False))
        replayed = [json.loads(line) for line in (work / f"trial{k}" / "replay" /
                                                  "events.jsonl").read_text().splitlines()]
        a, b = _recoveries(local), _recoveries(live)
        same = len(a) == len(b) and all(
            abs(x["t_detect"] - y["t_detect"]) <= period
            and x["executed_paths"] == y["executed_paths"] for x, y in zip(a, b, strict=True))
        rows.append({"trial": k, "seed": trial.seed, "leg": leg, "in_process": a,
                     "over_ros2": b, "same_detections_and_paths": same,
                     "replay_equals_live": _key(replayed) == _key(node.log.events),
                     "replay_detections": len(replay.summary["detections"]),
                     "messages": len(lat), "warm_up_samples": len(node.warm),
                     "wall_over_ros2_s": w1 - w0, "wall_in_process_s": w2 - w1})
        shown = [[(round(r["t_detect"], 4), r["executed_paths"]) for r in x] for x in (a, b)]
        print(f"trial {k}: in process {shown[0]}, over ROS 2 {shown[1]}: "
              f"{'same' if same else 'DIFFERENT'}; replay of the live bag "
              f"{'equals' if rows[-1]['replay_equals_live'] else 'differs from'} the node's log"
              f" ({len(lat)} messages, {w1 - w0:.1f} s over ROS 2, {w2 - w1:.1f} s in process)")
    latency = {"median_ms": statistics.median(all_lat) * 1e3, "p99_ms": _p(all_lat, 99) * 1e3,
               "median_no_planning_ms": statistics.median(plain_lat) * 1e3,
               "p99_no_planning_ms": _p(plain_lat, 99) * 1e3, "messages": len(all_lat)}
    print(f"message-to-status latency over DDS: median {latency['median_ms']:.2f} ms, p99 "
          f"{latency['p99_ms']:.2f} ms ({latency['messages']} messages); without planning: "
          f"median {latency['median_no_planning_ms']:.2f} ms, p99 "
          f"{latency['p99_no_planning_ms']:.2f} ms")
    out = {"what": __doc__.split("\n\n")[1].replace("\n", " "), "machine": machine(),
           "trials": rows, "latency": latency,
           "all_same": all(r["same_detections_and_paths"] for r in rows),
           "all_replays_equal": all(r["replay_equals_live"] for r in rows)}
    print(f"-> {write_json(out_folder, 'ros2_loop.json', out)}")


if __name__ == "__main__":
    app()

