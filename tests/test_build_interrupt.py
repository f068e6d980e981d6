"""Interrupted and failing builds (issue 6, §2), with a real ``hexcache build`` process.

Ctrl-C (SIGINT to the build, or to its whole process group as a terminal sends it),
SIGTERM and a killed worker, mid-forest and mid-write, leave no partial artefact, no
temporary file and no worker process, and an earlier artefact at the output path
byte-identical; a full disk (RLIMIT_FSIZE in the child) or an unwritable folder gives one
clear line and exit code 1.

Every child starts with SIGINT's default disposition, as from a shell prompt, however the
suite was started: a suite run in the background (``nohup pytest ... &``, some CI runners)
ignores SIGINT, children inherit that, and a build started so keeps ignoring it on purpose
(:func:`test_a_build_started_with_sigint_ignored_keeps_ignoring_it`).
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from hexrun.artefact.reader import load
from hexrun.artefact.schema import SCHEMA_VERSION

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="reads /proc; RLIMIT_FSIZE")

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "phantomx_tripod.toml"
GOLDEN = REPO / "tests" / "data" / f"golden_v{SCHEMA_VERSION}.h5"
HEXCACHE = Path(sys.executable).with_name("hexcache")
LONG = ["--seeds", "4", "--nodes-per-tree", "3000", "--jobs", "2", "--quiet"]  # ~20 s
SHORT = ["--seeds", "4", "--nodes-per-tree", "25", "--jobs", "2", "--quiet"]
INTERRUPTED = "interrupted: nothing was written\n"

# The CLI with a disk that stalls on the first dataset until a signal comes (a hang guard
# of a minute), and a marker file that appears then: the signal always hits the write
# phase, however long the test takes to send it.
SLOW_WRITE = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import hexcache.build.writer as writer
    real, marker = writer._dataset, Path(sys.argv.pop(1))
    def slow(f, name, arr):
        if not marker.exists():
            marker.touch()
            time.sleep(60)  # the signal handler's KeyboardInterrupt ends it
        real(f, name, arr)
    writer._dataset = slow
    from hexcache.cli import app
    app()
""")


def _children(pid: int) -> list[int]:
    """The forest workers of a build: forked children (same command line; an import may
    run a program of its own, e.g. ``uname -p``, before the build starts)."""
    try:
        kids = [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
        mine = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return []
    workers = []
    for kid in kids:
        try:
            if Path(f"/proc/{kid}/cmdline").read_bytes() == mine:
                workers.append(kid)
        except OSError:
            continue
    return workers


def _workers(pid: int) -> list[int]:
    """Wait until the build's forest workers run (children still forked after 50 ms: a
    program started by an import is only briefly a fork of its parent)."""
    def settled() -> list[int]:
        first = _children(pid)
        if not first:
            return []
        time.sleep(0.05)
        return [kid for kid in _children(pid) if kid in first]

    return _wait_for(settled)  # type: ignore[return-value]


def _cpu_ticks(pid: int) -> int:
    """User plus system CPU time a process has used [clock ticks] (0 when gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0
    return int(fields[11]) + int(fields[12])


def _growing(workers: list[int]) -> None:
    """Wait until every worker has grown its tree for a while (CPU time used, not a
    wall-clock sleep: a loaded machine only takes longer)."""
    ticks = max(1, os.sysconf("SC_CLK_TCK") // 10)  # 0.1 s of CPU
    _wait_for(lambda: all(_cpu_ticks(w) >= ticks or not _alive(w) for w in workers))


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(condition: Callable[[], object], timeout: float = 60.0) -> object:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError("timed out")


@pytest.fixture
def earlier(tmp_path: Path) -> Path:
    """An earlier artefact at the output path of the build."""
    return Path(shutil.copy(GOLDEN, tmp_path / "cache.h5"))


def _sigint(disposition: signal.Handlers, then: Callable[[], None] | None = None
            ) -> Callable[[], None]:
    """A ``preexec_fn``: in the child before exec, SIGINT's disposition (SIG_DFL: as a
    command typed at a shell prompt gets it, whatever this process has), then ``then``."""
    def preexec() -> None:
        signal.signal(signal.SIGINT, disposition)
        if then is not None:
            then()

    return preexec


def _spawn(cmd: list[str], *, preexec_fn: Callable[[], None] | None = None,
           sigint: signal.Handlers = signal.SIG_DFL, **popen: object
           ) -> subprocess.Popen[str]:
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_sigint(sigint, preexec_fn),
                            **popen)  # type: ignore[call-overload]


def _build(out: Path, args: list[str], **popen: object) -> subprocess.Popen[str]:
    return _spawn([str(HEXCACHE), "build", str(CONFIG), "--out", str(out), *args],
                  **popen)  # type: ignore[arg-type]


def _finish(proc: subprocess.Popen[str]) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=120)  # a hang guard, not a speed figure
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise
    return proc.returncode, out, err


def _untouched(path: Path, before: bytes) -> None:
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no temporary file


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "ctrl-c to the process group"])
def test_interrupting_the_forest_leaves_the_earlier_artefact(how: str, earlier: Path) -> None:
    before = earlier.read_bytes()
    group = how.startswith("ctrl-c")
    proc = _build(earlier, LONG, start_new_session=group)
    workers = _workers(proc.pid)
    _growing(workers)  # type: ignore[arg-type]  # mid-tree
    if group:
        os.killpg(proc.pid, signal.SIGINT)  # workers too, as a terminal's Ctrl-C
    else:
        proc.send_signal(signal.SIGINT if how == "SIGINT" else signal.SIGTERM)
    code, out, err = _finish(proc)
    assert (code, out, err) == (130, "", INTERRUPTED)
    _untouched(earlier, before)
    assert not any(_alive(w) for w in workers)  # type: ignore[union-attr]


def test_a_killed_worker_fails_the_build_in_one_line(earlier: Path) -> None:
    before = earlier.read_bytes()
    proc = _build(earlier, LONG)
    workers = _workers(proc.pid)
    _growing(workers)  # type: ignore[arg-type]
    os.kill(workers[0], signal.SIGKILL)  # type: ignore[index]
    code, out, err = _finish(proc)  # without the fix: waits for the lost tree forever
    assert code == 1 and out == ""
    assert err.startswith("error: the worker growing tree ") and err.count("\n") == 1, err
    assert "(killed by SIGKILL); nothing was written" in err
    _untouched(earlier, before)
    assert not any(_alive(w) for w in workers)  # type: ignore[union-attr]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupting_the_write_leaves_the_earlier_artefact(sig: signal.Signals,
                                                            earlier: Path) -> None:
    before = earlier.read_bytes()
    marker = earlier.with_name("writing")
    proc = _spawn([sys.executable, "-c", SLOW_WRITE, str(marker), "build", str(CONFIG),
                   "--out", str(earlier), *SHORT])
    _wait_for(marker.exists)  # the first dataset is being written into the temporary file
    assert [p.name for p in earlier.parent.glob(".cache.h5.*.tmp*")]
    proc.send_signal(sig)
    code, out, err = _finish(proc)
    assert (code, out, err) == (130, "", INTERRUPTED)
    marker.unlink()
    _untouched(earlier, before)


def _file_size_limit(limit: int) -> Callable[[], None]:
    def preexec() -> None:  # in the child: a disk that is full after ``limit`` bytes
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


def test_a_full_disk_gives_one_line_and_keeps_the_earlier_artefact(earlier: Path) -> None:
    before = earlier.read_bytes()
    proc = _build(earlier, SHORT, preexec_fn=_file_size_limit(32 * 1024))
    code, out, err = _finish(proc)
    assert code == 1 and out == ""
    assert err.startswith(f"error: {earlier}:") and err.count("\n") == 1, err
    assert "cannot write the artefact (File too large)" in err
    _untouched(earlier, before)


_PR_CAPBSET_DROP = 24
_CAP_DAC = (1, 2)  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH: what lets root write anywhere


def _without_root_override() -> None:
    """In the child before exec: drop the capabilities that let root ignore file
    permissions from the bounding set, so the build runs as a root bound by them."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    for cap in _CAP_DAC:
        if libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def _can_drop_root_override() -> bool:
    try:
        subprocess.run(["true"], preexec_fn=_without_root_override, check=True)
    except (OSError, subprocess.SubprocessError):
        return False
    return True


def _unwritable(tmp_path: Path, kind: str) -> tuple[Path, dict[str, object]]:
    if kind == "read-only folder":
        folder = tmp_path / "ro"
        folder.mkdir()
        folder.chmod(0o555)
        if os.geteuid() != 0:
            return folder / "cache.h5", {}
        if not _can_drop_root_override():  # as CI runs: root, but maybe not allowed to drop
            pytest.skip("root writes into read-only folders and cannot drop that here")
        return folder / "cache.h5", {"preexec_fn": _without_root_override}
    folder = Path("/sys")  # root may "access" it but cannot create files there
    try:
        (folder / ".hexstab-probe").touch()
    except OSError:
        return folder / "cache.h5", {}
    pytest.skip("/sys is writable here")


@pytest.mark.parametrize("kind", ["read-only folder", "a folder root cannot write"])
def test_an_unwritable_folder_fails_before_building(kind: str, tmp_path: Path) -> None:
    out, popen = _unwritable(tmp_path, kind)
    huge = ["--seeds", "48", "--nodes-per-tree", "1000000", "--jobs", "2", "--quiet"]
    proc = _build(out, huge, **popen)  # hours of growing: only a refusal up front ends it
    code, stdout, err = _finish(proc)
    assert code == 1 and stdout == ""
    assert err.startswith(f"error: cannot write {out}: folder ") and err.count("\n") == 1, err
    assert "is not writable" in err
    assert not out.exists()


# The CLI whose build is followed at once by a signal: the moment after the artefact was
# written and before the command's last line (the race of issue 12, item 6).
SIGNAL_AFTER_WRITE = textwrap.dedent("""
    import os, signal, sys
    import hexcache.cli as cli
    import hexcache.cli.build as command
    real, sig = command.build_cache, getattr(signal, sys.argv.pop(1))
    def build_then_signal(*args, **kwargs):
        report = real(*args, **kwargs)
        os.kill(os.getpid(), sig)
        return report
    command.build_cache = build_then_signal
    cli.app()
""")


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_after_the_write_says_the_artefact_was_written(sig: str,
                                                               earlier: Path) -> None:
    before = earlier.read_bytes()
    proc = _spawn([sys.executable, "-c", SIGNAL_AFTER_WRITE, sig, "build", str(CONFIG),
                   "--out", str(earlier), *SHORT])
    code, out, err = _finish(proc)
    assert code == 130 and out == ""
    assert err == f"interrupted after {earlier} was written (it is complete)\n", err
    assert earlier.read_bytes() != before and load(earlier).n_points == 100


def test_a_build_started_with_sigint_ignored_keeps_ignoring_it(earlier: Path) -> None:
    """A command a script starts in the background (``cmd &``: the shell ignores SIGINT in
    it, so that the terminal's Ctrl-C stops the foreground job only) inherits SIGINT
    ignored, and the build, like Python and any POSIX program, leaves it so: SIGINT does not
    stop it; SIGTERM (``kill``) still stops it cleanly."""
    before = earlier.read_bytes()
    proc = _spawn([sys.executable, "-c", SIGNAL_AFTER_WRITE, "SIGINT", "build", str(CONFIG),
                   "--out", str(earlier), *SHORT], sigint=signal.SIG_IGN)
    code, out, err = _finish(proc)
    assert (code, err) == (0, ""), err
    assert out.startswith("built ")
    assert earlier.read_bytes() != before and load(earlier).n_points == 100
    earlier.write_bytes(before)
    proc = _spawn([sys.executable, "-c", SIGNAL_AFTER_WRITE, "SIGTERM", "build", str(CONFIG),
                   "--out", str(earlier), *SHORT], sigint=signal.SIG_IGN)
    code, out, err = _finish(proc)
    assert (code, out) == (130, "")
    assert err == f"interrupted after {earlier} was written (it is complete)\n", err


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_at_any_moment_leaves_old_or_complete_new(sig: signal.Signals,
                                                           earlier: Path) -> None:
    """Signals spread over a whole build from its first worker on (forest, index, write,
    exit): the file at the path is always either the earlier one, with "interrupted" and
    exit code 130, or a complete new one -- the build had finished: exit 0; or killed by the
    signal while the interpreter exits (the handlers are gone); or, in the CLI's window
    between the build returning and its last line, "interrupted after ... was written"."""
    before = earlier.read_bytes()
    # long enough to aim at, the forest most of it (the compiled checks grow a 200-node tree
    # in ~10 ms): two tree groups of two 2,000-node trees, about a second each
    args = ["--seeds", "4", "--nodes-per-tree", "2000", "--jobs", "2", "--quiet"]
    proc = _build(earlier.with_name("timing.h5"), args)
    _workers(proc.pid)
    t0 = time.monotonic()
    assert _finish(proc)[0] == 0
    earlier.with_name("timing.h5").unlink()
    duration = time.monotonic() - t0  # from the first worker to the end
    outcomes: dict[str, int] = {}
    runs = 16
    for k in range(runs):
        proc = _build(earlier, args)
        _workers(proc.pid)
        time.sleep(duration * k / runs)  # over the whole build, its write and its exit
        proc.send_signal(sig)
        code, _, err = _finish(proc)
        assert sorted(p.name for p in earlier.parent.iterdir()) == [earlier.name], err
        if earlier.read_bytes() == before:
            assert (code, err) == (130, INTERRUPTED), err
            outcome = "interrupted"
        else:  # finished before the signal: a complete, valid new artefact
            assert code in (0, 130, -sig), (code, err)  # -sig: during the exit
            assert "Traceback" not in err, err
            if code == 130:  # the signal came after the write: it says so
                assert err == f"interrupted after {earlier} was written (it is complete)\n"
            assert load(earlier).n_points == 8000
            earlier.write_bytes(before)
            outcome = {0: "finished", 130: "written, reported as written"}.get(
                code, "written, killed while exiting")
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    print(outcomes)
    assert outcomes.get("interrupted", 0) >= runs // 3, outcomes  # the signals hit the build


def test_a_signal_inside_a_finaliser_prints_no_traceback() -> None:
    """Python runs signal handlers between any two bytecodes, also in a weakref callback or
    ``__del__``, where the handler's KeyboardInterrupt is "ignored" with a traceback on
    stderr: inside the build's block it is kept quiet, remembered, and raised again at the
    next check."""
    code = textwrap.dedent('''
        import gc, os, signal
        from hexcache.build import interrupt_on_signals

        class Finalised:
            def __del__(self):
                os.kill(os.getpid(), signal.SIGINT)
                for _ in range(10000):  # the handler runs here, inside the finaliser
                    pass

        with interrupt_on_signals() as interrupt:
            Finalised()
            gc.collect()
            try:
                interrupt.check()
            except KeyboardInterrupt as exc:
                print("raised again:", exc)
        ''')
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, preexec_fn=_sigint(signal.SIG_DFL))
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr
    assert done.stdout == "raised again: signal SIGINT\n"
