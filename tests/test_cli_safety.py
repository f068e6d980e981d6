"""The command line never destroys an input or another command's results, leaves nothing behind
when it fails, gives every file it writes the umask's permissions, and answers every mistake
with one line naming what was wrong (issue 24)."""

from __future__ import annotations

import json
import os
import re
import shutil
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from bag_helpers import bag_path, closed_loop, stream_records, write_bag
from typer.testing import CliRunner

from hexcache.cli import app
from hexcache.output import MANIFEST, removed_on_failure
from hexcache.validity import SLOWER_NOTE
from hexrun.artefact.reader import load
from hexrun.atomic import atomic_path, output_mode, write_text_atomically
from hexrun.config import load_config, load_runtime_config
from hexrun.errors import ConfigError
from hexrun.model.robot import build_robot

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "phantomx_tripod.toml"
URDF = ROOT / "configs" / "phantomx_long_tibia.urdf"
TINY = ["--seeds", "2", "--nodes-per-tree", "5", "--jobs", "1", "--quiet"]


def run(*args: object) -> Any:
    return CliRunner().invoke(app, [str(a) for a in args])


def one_line(result: Any, code: int = 1) -> str:
    """The single stderr line of a failed command (and no traceback, nothing on stdout)."""
    assert result.exit_code == code, (result.exit_code, result.output)
    assert "Traceback" not in result.output and result.stdout == ""
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: "), result.stderr
    return result.stderr.rstrip("\n")


@pytest.fixture
def own_config(tmp_path: Path) -> Path:
    """A copy of the default config and its URDF in tmp_path (so they may be targeted)."""
    shutil.copy(URDF, tmp_path / URDF.name)
    return Path(shutil.copy(CONFIG, tmp_path / "robot.toml"))


@pytest.fixture
def umask_027() -> Iterator[None]:
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


# ---------------------------------------------------------------- 1. outputs never destroy inputs
@pytest.mark.parametrize("target", ["config", "URDF", "symlink to the config",
                                    "config by a relative path"])
def test_build_refuses_to_write_over_its_inputs(target: str, own_config: Path,
                                                tmp_path: Path, monkeypatch: Any) -> None:
    before = _snapshot(tmp_path)
    out = {"config": own_config, "URDF": tmp_path / URDF.name,
           "symlink to the config": tmp_path / "link.h5",
           "config by a relative path": Path("sub") / ".." / own_config.name}[target]
    if target.startswith("symlink"):
        out.symlink_to(own_config)
        before = _snapshot(tmp_path)
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path)
    line = one_line(run("build", own_config, "--out", out, *TINY))
    what = "URDF" if target == "URDF" else "config"
    assert line == f"error: --out {out} is the {what} this command reads; choose another path"
    assert _snapshot(tmp_path) == before


def test_build_refuses_its_cycle_file_and_a_failed_block_removes_what_it_made(
        tmp_path: Path) -> None:
    cycle = tmp_path / "cycle.csv"
    assert run("record-cycle", CONFIG, "--out", cycle, "--samples", "16").exit_code == 0
    before = cycle.read_bytes()
    line = one_line(run("build", CONFIG, "--cycle", cycle, "--out", cycle, *TINY))
    assert line == f"error: --out {cycle} is the cycle file this command reads; choose " \
                   "another path"
    assert cycle.read_bytes() == before
    made = tmp_path / "a" / "b"
    with pytest.raises(KeyboardInterrupt), removed_on_failure(made):  # Ctrl-C, too
        made.mkdir(parents=True)
        (made / "part.csv").write_text("x", encoding="utf-8")
        raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cycle.csv"]
    with removed_on_failure(tmp_path):  # a folder that was there stays when the block ends
        pass
    with pytest.raises(RuntimeError), removed_on_failure(tmp_path):  # or fails
        raise RuntimeError
    assert cycle.read_bytes() == before


def test_record_cycle_and_inspect_refuse_their_inputs(own_config: Path, tmp_path: Path,
                                                      runtime_artefact: Path) -> None:
    before = own_config.read_bytes()
    line = one_line(run("record-cycle", own_config, "--out", own_config))
    assert line == f"error: --out {own_config} is the config this command reads; choose " \
                   "another path"
    assert own_config.read_bytes() == before
    artefact = Path(shutil.copy(runtime_artefact, tmp_path / "cache.h5"))
    kept = artefact.read_bytes()
    line = one_line(run("inspect", artefact, "--plot", artefact))
    assert line == f"error: --plot {artefact} is the artefact this command reads; choose " \
                   "another path"
    assert artefact.read_bytes() == kept


@pytest.mark.parametrize("command", ["build", "record-cycle", "inspect --plot"])
def test_an_existing_file_of_another_kind_is_not_replaced(command: str, tmp_path: Path,
                                                          runtime_artefact: Path) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n", encoding="utf-8")
    args = {"build": ["build", CONFIG, "--out", notes, *TINY],
            "record-cycle": ["record-cycle", CONFIG, "--out", notes, "--samples", "16"],
            "inspect --plot": ["inspect", runtime_artefact, "--plot", notes]}[command]
    option, kind = {"build": ("--out", "a hexstab artefact"),
                    "record-cycle": ("--out", "a cycle file"),
                    "inspect --plot": ("--plot", "a PNG image")}[command]
    line = one_line(run(*args))
    assert line == f"error: {option} {notes} exists and is not {kind}, so it is not " \
                   "replaced; choose another path (or remove that file)"
    assert notes.read_text(encoding="utf-8") == "my notes\n"


def test_a_file_of_its_own_kind_is_rebuilt_in_place(tmp_path: Path, runtime_artefact: Path
                                                    ) -> None:
    out = Path(shutil.copy(runtime_artefact, tmp_path / "cache.h5"))
    result = run("build", CONFIG, "--out", out, *TINY)
    assert result.exit_code == 0, result.output
    assert load(out).n_points == 10
    cycle = tmp_path / "cycle.csv"
    for samples in ("16", "32"):
        result = run("record-cycle", CONFIG, "--out", cycle, "--samples", samples)
        assert result.exit_code == 0, result.output
    assert cycle.read_text(encoding="utf-8").count("\n") == 32 + 3
    png = tmp_path / "cloud.png"
    for _ in range(2):
        assert run("inspect", out, "--plot", png).exit_code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache.h5", "cloud.png", "cycle.csv"]


def _experiment_folder(folder: Path, *, manifest: bool) -> dict[str, bytes]:
    folder.mkdir(parents=True)
    (folder / "runs.csv").write_text("leg,condition\n", encoding="utf-8")
    (folder / "summary.json").write_text('{"experiment": true}\n', encoding="utf-8")
    if manifest:
        (folder / MANIFEST).write_text(json.dumps({"command": "experiment"}), encoding="utf-8")
    return _snapshot(folder)


@pytest.mark.parametrize("manifest", [True, False], ids=["manifest", "known files"])
def test_replay_never_overwrites_an_experiments_folder_without_force(
        manifest: bool, runtime_artefact: Path, tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    before = _experiment_folder(sim, manifest=manifest)
    args = ["replay", CONFIG, "--artefact", runtime_artefact, "--bag", tmp_path / "none.bag",
            "--out", sim]
    line = one_line(run(*args))
    if manifest:
        assert line == f"error: --out {sim} holds the results of 'hexcache experiment' " \
                       f"({MANIFEST}); choose another folder, or add --force to overwrite them"
    else:
        assert line == f"error: --out {sim} holds summary.json, not written by 'hexcache " \
                       "replay'; choose another folder, or add --force to overwrite them"
    assert _snapshot(sim) == before
    # --force passes the check (and then the missing bag stops it; the folder stays as it was)
    line = one_line(run(*args, "--force"))
    assert "no such bag" in line
    assert _snapshot(sim) == before


def test_replay_refuses_the_bag_folder_and_experiment_a_replays_folder(
        runtime_artefact: Path, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n", encoding="utf-8")
    line = one_line(run("replay", CONFIG, "--artefact", runtime_artefact, "--bag", bag,
                        "--out", bag))
    assert line == f"error: --out {bag} is the bag this command reads; choose another path"
    replayed = tmp_path / "replay"
    replayed.mkdir()
    (replayed / "events.jsonl").write_text("", encoding="utf-8")
    (replayed / "summary.json").write_text("{}\n", encoding="utf-8")
    line = one_line(run("experiment", CONFIG, "--out", replayed, "--quick", "--conditions",
                        "none"))
    assert line == f"error: --out {replayed} holds summary.json, not written by 'hexcache " \
                   "experiment'; choose another folder, or add --force to overwrite them"
    line = one_line(run("experiment", CONFIG, "--out", runtime_artefact, "--artefact",
                        runtime_artefact, "--quick"))
    assert line == f"error: --out {runtime_artefact} is the artefact this command reads; " \
                   "choose another path"


def test_failed_runs_leave_no_folder_and_no_file(runtime_artefact: Path, tmp_path: Path
                                                 ) -> None:
    not_an_artefact = tmp_path / "fake.h5"
    not_an_artefact.write_bytes(b"not HDF5")
    runs = {
        "experiment": ["experiment", CONFIG, "--artefact", not_an_artefact, "--quick",
                       "--conditions", "both", "--out", tmp_path / "a" / "sim"],
        "replay": ["replay", CONFIG, "--artefact", runtime_artefact, "--bag",
                   tmp_path / "none.bag", "--out", tmp_path / "b" / "replay"],
        "build": ["build", CONFIG, "--cycle", tmp_path / "none.csv", "--out",
                  tmp_path / "c" / "cache.h5", *TINY],
        "record-cycle": ["record-cycle", CONFIG, "--from-bag", tmp_path / "none.bag",
                         "--out", tmp_path / "d" / "cycle.csv"],
        "inspect --plot": ["inspect", not_an_artefact, "--plot", tmp_path / "e" / "x.png"],
    }
    for command, args in runs.items():
        one_line(run(*args))
        assert sorted(p.name for p in tmp_path.iterdir()) == ["fake.h5"], command


def test_every_writer_gives_the_umasks_permissions(umask_027: None, runtime_artefact: Path,
                                                   tmp_path: Path) -> None:
    """0o666 less the umask for every new file (mkstemp alone makes 0o600); a replaced file
    keeps its own permissions."""
    cache = load(runtime_artefact)
    samples, _ = closed_loop(cache, load_runtime_config(CONFIG))
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap",
                    stream_records(samples, cache.joint_names, "mcap"))
    out = tmp_path / "replay"
    result = run("replay", CONFIG, "--artefact", runtime_artefact, "--bag", bag, "--out", out)
    assert result.exit_code == 0, result.output
    assert run("build", CONFIG, "--out", tmp_path / "cache.h5", *TINY).exit_code == 0
    assert run("record-cycle", CONFIG, "--out", tmp_path / "c.csv", "--samples", "16"
               ).exit_code == 0
    assert run("inspect", runtime_artefact, "--plot", tmp_path / "cloud.png").exit_code == 0
    written = [*out.iterdir(), tmp_path / "cache.h5", tmp_path / "c.csv", tmp_path / "cloud.png"]
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["events.jsonl", "summary.json", "plans.json", "replay.png", MANIFEST])
    assert {p.name: oct(p.stat().st_mode & 0o777) for p in written} == {
        p.name: oct(0o640) for p in written}
    manifest = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    assert manifest["command"] == "replay"
    assert manifest["files"] == ["events.jsonl", "plans.json", "replay.png", "summary.json"]
    # the same command may write into its own folder again
    again = run("replay", CONFIG, "--artefact", runtime_artefact, "--bag", bag, "--out", out)
    assert again.exit_code == 0, again.output
    kept = tmp_path / "kept.txt"
    kept.write_text("x", encoding="utf-8")
    kept.chmod(0o604)
    write_text_atomically(kept, "y")
    assert kept.stat().st_mode & 0o777 == 0o604 and kept.read_text(encoding="utf-8") == "y"
    assert output_mode(tmp_path / "new.txt") == 0o640
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "never.txt") as tmp:
        tmp.write_text("partial", encoding="utf-8")
        raise RuntimeError
    assert not (tmp_path / "never.txt").exists()
    assert not list(tmp_path.glob(".never.txt.*"))


# ---------------------------------------------------------------- 2. one line for every mistake
def _config_with_urdf(tmp_path: Path, content: bytes | None) -> Path:
    """The default config pointing at a URDF with ``content`` (None: a folder)."""
    urdf = tmp_path / "robot.urdf"
    if content is None:
        urdf.mkdir()
    else:
        urdf.write_bytes(content)
    text = CONFIG.read_text(encoding="utf-8").replace(
        'urdf = "phantomx_long_tibia.urdf"', f'urdf = "{urdf.as_posix()}"')
    path = tmp_path / "robot.toml"
    path.write_text(text, encoding="utf-8")
    return path


URDFS = {
    "binary": (os.urandom(64).replace(b"<", b"") + b"\xff",
               "expected a URDF, which is UTF-8 text (byte "),
    "latin-1": ("<robot name='bøt'/>".encode("latin-1"),
                "expected a URDF, which is UTF-8 text (byte 14 is not: a binary file?)"),
    "empty": (b"", "expected a URDF (the file is empty)"),
    "not XML": (b"hello", "URDF is not well-formed XML"),
    "a folder": (None, "expected an existing file"),
}


@pytest.mark.parametrize("command", ["build", "record-cycle"])
@pytest.mark.parametrize("kind", list(URDFS))
def test_a_bad_urdf_is_one_line(kind: str, command: str, tmp_path: Path) -> None:
    content, says = URDFS[kind]
    config = _config_with_urdf(tmp_path, content)
    out = tmp_path / "new" / ("cache.h5" if command == "build" else "cycle.csv")
    line = one_line(run(command, config, "--out", out, *(TINY if command == "build" else [])))
    assert line.startswith("error: config key 'robot") and says in line, line
    assert not (tmp_path / "new").exists()


def _usage(*args: object) -> str:
    return one_line(run(*args), code=2)


def test_option_mistakes_are_named_as_options(runtime_artefact: Path, tmp_path: Path) -> None:
    out, art = tmp_path / "out", runtime_artefact
    replay = ["replay", CONFIG, "--artefact", art, "--bag", tmp_path / "b.bag", "--out", out]
    experiment = ["experiment", CONFIG, "--out", out, "--quick"]
    cases = {
        ("build", CONFIG, "--out", out, "--mode", "tip"):
            "error: --mode: 'tip' is not one of tips, orientation, both",
        (*replay, "--mode", "tip"): "error: --mode: 'tip' is not one of tips, orientation, both",
        (*replay, "--imu-frame", "ned"): "error: --imu-frame: 'ned' is not one of flu, frd",
        (*experiment, "--conditions", "bogus"):
            "error: --conditions: 'bogus' is not one of none, orientation, tips, both, pid, "
            "both+pid",
        (*experiment, "--conditions", "none,bogus"):
            "error: --conditions: 'bogus' is not one of none, orientation, tips, both, pid, "
            "both+pid",
        (*experiment, "--conditions", "tips"):
            "error: --artefact: missing; the conditions tips need a cache artefact (hexcache "
            "build writes one), or choose --conditions without them",
        (*experiment, "--conditions", "none", "--legs", "lf,bogus"):
            "error: --legs: 'bogus' is not one of lf, rf, lm, rm, lr, rr",
        (*experiment, "--conditions", "none", "--scenario", "bogus"):
            "error: --scenario: 'bogus' is not one of plate, ice, hole, push, slope, course",
        (*experiment, "--bag", "zip"): "error: --bag: 'zip' is not one of rosbag1, sqlite3, mcap",
        (*experiment, "--stream", "test"): "error: --stream: 'test' is not one of reported, tuning",
        ("experiment", CONFIG, "--out", out, "--randomised", "2", "--compute-scale", "2"):
            "error: --compute-scale: not with --randomised (set [experiment] compute_scale in "
            "the config instead)",
        ("experiment", CONFIG, "--out", out, "--randomised", "2", "--scheduler", "tcp://h:1"):
            "error: --scheduler: not with --randomised (randomised runs are local)",
        ("experiment", CONFIG, "--out", out, "--bag", "mcap", "--scheduler", "tcp://h:1"):
            "error: --bag: not with --scheduler (bags come from local runs only)",
        ("build", CONFIG, "--out", out, "--seeds", "0"):
            "error: --seeds: '0' should be greater than or equal to 1",
        ("build", CONFIG, "--out", out, "--seeds", "abc"):
            "error: --seeds: 'abc' should be a valid integer, unable to parse string as an "
            "integer",
        ("experiment", CONFIG, "--out", out, "--plain-walk", "long"):
            "error: --plain-walk: 'long' should be a valid number, unable to parse string as a "
            "number",
        ("build", CONFIG): "error: missing option --out",
        ("build", "--out", out): "error: missing argument CONFIG",
        ("inspect", art, "--verify", "true"): "error: got unexpected extra argument(s) (true)",
        ("bogus",): "error: no such command 'bogus'",
        ("build", CONFIG, "--out", out, "--bogus"):
            "error: no such option: --bogus (Possible options: --jobs, --out)",
    }
    for args, expected in cases.items():
        assert _usage(*args) == expected, args
    assert not out.exists()


def test_file_mistakes_are_one_line(runtime_artefact: Path, tmp_path: Path) -> None:
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x89HDF\r\n\x1a\n\xff\xfe")
    out = tmp_path / "out.h5"
    for args in (["build", tmp_path / "none.toml", "--out", out],
                 ["build", tmp_path, "--out", out],
                 ["build", binary, "--out", out],
                 ["build", CONFIG, "--out", out, "--cycle", tmp_path / "none.csv", *TINY],
                 ["build", CONFIG, "--out", tmp_path, *TINY],
                 ["inspect", tmp_path / "none.h5"],
                 ["inspect", tmp_path],
                 ["inspect", CONFIG],
                 ["replay", CONFIG, "--artefact", CONFIG, "--bag", tmp_path, "--out",
                  tmp_path / "r"],
                 ["record-cycle", CONFIG, "--out", tmp_path / "c.csv", "--from-bag", tmp_path]):
        one_line(run(*args))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["binary.toml"]


def test_help_lists_choices_shows_flags_as_flags_and_escapes_brackets() -> None:
    def help_of(command: str) -> str:
        result = CliRunner().invoke(app, [command, "--help"], env={"COLUMNS": "200"})
        assert result.exit_code == 0
        return re.sub(r"\s+", " ", re.sub("[│╭╮╰╯─]", " ", result.stdout))

    pages = {c: help_of(c) for c in ("build", "inspect", "replay", "record-cycle",
                                     "experiment")}
    for command, text in pages.items():
        assert "<bool>" not in text, command
        assert re.search(r"default: (build|gait|runtime|constraints|experiment)\.", text) is None
    experiment = pages["experiment"]
    assert "<list[none|orientation|tips|both|pid|both+pid]>" in experiment
    assert "<rosbag1|sqlite3|mcap>" in experiment
    assert "or the config's [scenario.NAME];" in experiment
    assert "the config's [experiment] compute_scale; 1 if it has none" in experiment
    assert "the config's [experiment] plain_walk_s; 60 s if it has none" in experiment
    assert "<tips|orientation|both>" in pages["build"] and "<flu|frd>" in pages["replay"]
    assert "--verify Re-check" in pages["inspect"]
    for command in ("replay", "experiment"):  # the option is spelt as the folder is, too
        assert "--artefact" in pages[command] and "--artifact" in pages[command]


# ---------------------------------------------------------------- 3. the CLI's own figures
def test_the_slowdown_note_states_no_figure_of_its_own() -> None:
    assert re.search(r"\d\s*(x|\N{MULTIPLICATION SIGN})", SLOWER_NOTE) is None
    assert "docs/measurements.md" in SLOWER_NOTE
    assert (ROOT / "docs" / "measurements.md").is_file()


def test_the_build_line_rate_is_its_points_over_its_forest_seconds(tmp_path: Path) -> None:
    result = run("build", CONFIG, "--out", tmp_path / "c.h5", "--seeds", "4",
                 "--nodes-per-tree", "50", "--jobs", "1", "--quiet")
    assert result.exit_code == 0, result.output
    m = re.match(r"built ([\d,]+) points in 4 trees in [\d.]+ s \(the forest in ([\d.]+) s: "
                 r"([\d,]+) nodes/s\) -> ", result.stdout)
    assert m is not None, result.stdout
    points, seconds, rate = (float(g.replace(",", "")) for g in m.groups())
    assert points == 200
    half_step = 0.005  # the printed seconds are rounded to 0.01
    assert points / (seconds + half_step) <= rate + 0.5
    assert rate - 0.5 <= points / max(seconds - half_step, 1e-9)


def test_the_period_check_prints_the_artefacts_period_in_full(runtime_artefact: Path) -> None:
    from hexsim.experiment.run.protocol import setup_for

    config = load_config(CONFIG)
    cache = load(runtime_artefact)
    assert cache.cycle_period is not None
    off = replace(config, gait=replace(config.gait, period=cache.cycle_period * (1 + 3e-6)))
    with pytest.raises(ConfigError) as err:
        setup_for(off, build_robot(off), cache)
    shown = re.search(r"cycle period \(([\d.]+) s\)", str(err.value))
    assert shown is not None, str(err.value)
    assert float(shown.group(1)) == pytest.approx(cache.cycle_period, rel=1e-11)
    assert float(shown.group(1)) != pytest.approx(off.gait.period, rel=1e-9)


def test_python_m_hexcache_entry_runs_the_command_line() -> None:
    """It used to import the module and exit 0 without doing anything."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "hexcache.entry", "--version"], cwd=ROOT,
                          capture_output=True, text=True, check=False, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert (done.returncode, done.stdout.split()[0]) == (0, "hexcache"), done.stderr
