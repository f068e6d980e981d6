"""The hexstab-cycle v1 text format: exact round trip and one clear error per bad file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexcache.build.cycle_file import FORMAT_LINE, read_cycle, write_cycle
from hexrun.cycle import Cycle
from hexrun.errors import CycleError

NAMES = tuple(f"{leg}_{j}_joint" for leg in ("lf", "rf", "lm", "rm", "lr", "rr")
              for j in ("coxa", "femur", "tibia"))


def _cycle(n: int = 12, seed: int = 0, period: float | None = 1.3) -> Cycle:
    rng = np.random.default_rng(seed)
    phase = np.arange(n) / n
    q = rng.uniform(-np.pi, np.pi, (n, len(NAMES)))
    q[0, 0] = 1e-300  # extremes survive too
    q[1, 0] = -0.0
    return Cycle(phase=phase, time=phase * (period or 1.0), q=q, joint_names=NAMES, period=period)


def _lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines()


def _write_lines(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.fixture
def good_file(tmp_path: Path) -> Path:
    return write_cycle(tmp_path / "cycle.csv", _cycle())


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("period", [1.3, None])
def test_round_trip_is_exact(tmp_path: Path, seed: int, period: float | None) -> None:
    cycle = _cycle(n=40, seed=seed, period=period)
    path = write_cycle(tmp_path / "sub" / "c.csv", cycle)  # creates the folder
    back = read_cycle(path, NAMES)
    np.testing.assert_array_equal(back.phase, cycle.phase)
    np.testing.assert_array_equal(back.time, cycle.time)
    np.testing.assert_array_equal(back.q, cycle.q)
    assert back.joint_names == NAMES
    assert back.period == period
    assert not back.q.flags.writeable
    assert [p.name for p in path.parent.iterdir()] == ["c.csv"]  # no temporary left behind


def test_layout(good_file: Path) -> None:
    lines = _lines(good_file)
    assert lines[0] == FORMAT_LINE == "# hexstab-cycle v1"
    assert lines[1] == "# period_s=1.3"
    assert lines[2] == "phase,time_s," + ",".join(NAMES)
    assert len(lines) == 3 + 12


def test_overwrite_replaces(tmp_path: Path) -> None:
    path = write_cycle(tmp_path / "c.csv", _cycle(n=20))
    write_cycle(path, _cycle(n=10))
    assert read_cycle(path, NAMES).n_samples == 10


def test_reordered_columns_metadata_and_blank_lines_are_read(good_file: Path) -> None:
    lines = _lines(good_file)
    rows = [line.split(",") for line in lines[2:]]
    perm = [0, 1, *reversed(range(2, 2 + len(NAMES)))]
    shuffled = [",".join(r[i] for i in perm) for r in rows]
    path = _write_lines(good_file, [lines[0], "# source=robot log 42", "# free text",
                                    lines[1], "", *shuffled, "", ""])
    back = read_cycle(path, NAMES)
    np.testing.assert_array_equal(back.q, _cycle().q)
    assert back.period == 1.3


def test_crlf_and_bom_are_read(good_file: Path) -> None:
    text = "\ufeff" + good_file.read_text(encoding="utf-8").replace("\n", "\r\n")
    good_file.write_bytes(text.encode("utf-8"))
    assert read_cycle(good_file, NAMES).n_samples == 12


def _edit(path: Path, index: int, new: str | None) -> Path:
    """Replace (or with None delete) line ``index`` (0-based) of the file."""
    lines = _lines(path)
    if new is None:
        del lines[index]
    else:
        lines[index] = new
    return _write_lines(path, lines)


def _replace_field(path: Path, index: int, col: int, value: str) -> Path:
    lines = _lines(path)
    fields = lines[index].split(",")
    fields[col] = value
    lines[index] = ",".join(fields)
    return _write_lines(path, lines)


# Each case: how to break the file, and a regex the one-line message must match.
# Data rows start at 0-based line 3 (file line 4).
BAD_CASES = {
    "format line missing": (lambda p: _edit(p, 0, None), r":1: not a cycle file: expected"),
    "wrong format name": (lambda p: _edit(p, 0, "# other-format v1"), r":1: not a cycle file"),
    "newer major": (lambda p: _edit(p, 0, "# hexstab-cycle v2"), r":1: .*newer.*upgrade hexstab"),
    "bad version": (lambda p: _edit(p, 0, "# hexstab-cycle vX"), r":1: unreadable format version"),
    "bad period": (lambda p: _edit(p, 1, "# period_s=-1"), r":2: 'period_s=-1' must be"),
    "no header": (lambda p: _write_lines(p, _lines(p)[:2]), r"no header row; expected 'phase,"),
    "missing joint": (lambda p: _edit(p, 2, ",".join(["phase", "time_s", *NAMES[:-1]])),
                      r":3: header lacks joints rr_tibia_joint; expected .*lf_coxa_joint"),
    "wrong joint": (lambda p: _edit(p, 2, ",".join(["phase", "time_s", "knee", *NAMES[1:]])),
                    r":3:3: unknown column 'knee'; expected .*lf_coxa_joint, lf_femur_joint"),
    "repeated joint": (lambda p: _edit(p, 2, ",".join(["phase", "time_s", *NAMES, NAMES[0]])),
                       r":3:21: joint 'lf_coxa_joint' appears twice"),
    "wrong fixed columns": (lambda p: _edit(p, 2, ",".join(["t", "phase", *NAMES])),
                            r":3: header must start with 'phase,time_s'"),
    "nan": (lambda p: _replace_field(p, 5, 4, "nan"),
            r":6:5: column 'lf_tibia_joint': 'nan' is not finite"),
    "inf": (lambda p: _replace_field(p, 5, 2, "-inf"), r":6:3: .*'-inf' is not finite"),
    "text": (lambda p: _replace_field(p, 4, 7, "__import__('os')"),
             r":5:8: column 'rf_tibia_joint': .* is not a number"),
    "empty field": (lambda p: _replace_field(p, 4, 1, ""), r":5:2: column 'time_s': '' is not"),
    "phase not increasing": (lambda p: _replace_field(p, 6, 0, "0.0"),
                             r":7:1: phase 0.0 does not increase"),
    "time not increasing": (lambda p: _replace_field(p, 6, 1, "0.0"),
                            r":7:2: time_s 0.0 does not increase"),
    "phase is 1": (lambda p: _replace_field(p, 14, 0, "1.0"), r":15:1: phase 1.0 is outside"),
    "negative phase": (lambda p: _replace_field(p, 3, 0, "-0.01"), r":4:1: phase -0.01 is outside"),
    "too few samples": (lambda p: _write_lines(p, _lines(p)[:10]),
                        r"7 samples; a cycle needs at least 8"),
    "ragged short": (lambda p: _edit(p, 8, _lines(p)[8].rsplit(",", 1)[0]),
                     r":9: 19 fields, the header has 20"),
    "ragged long": (lambda p: _edit(p, 8, _lines(p)[8] + ",0.5"), r":9: 21 fields"),
    "comment after header": (lambda p: _edit(p, 9, "# late"), r":10: comment after the header"),
    "empty file": (lambda p: _write_lines(p, []), r"empty file; expected the format line"),
}


@pytest.mark.parametrize("case", BAD_CASES)
def test_bad_file_gives_one_line_cycle_error(good_file: Path, case: str) -> None:
    breaker, pattern = BAD_CASES[case]
    path = breaker(good_file)
    with pytest.raises(CycleError) as info:
        read_cycle(path, NAMES)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    assert info.match(pattern)


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(CycleError, match=r"missing\.csv: cannot read cycle file"):
        read_cycle(tmp_path / "missing.csv", NAMES)
    with pytest.raises(CycleError, match="cannot read cycle file"):
        read_cycle(tmp_path, NAMES)  # a folder
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(CycleError, match="not a UTF-8 text cycle file"):
        read_cycle(binary, NAMES)


def test_unwritable_joint_name(tmp_path: Path) -> None:
    n = 8
    phase = np.arange(n) / n
    cycle = Cycle(phase, phase, np.zeros((n, 2)), ("a,b", "c"))
    with pytest.raises(CycleError, match="cannot be written"):
        write_cycle(tmp_path / "c.csv", cycle)
    assert not list(tmp_path.iterdir())


def test_write_failure_is_a_cycle_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    with pytest.raises(CycleError, match="cannot write cycle file"):
        write_cycle(blocker / "c.csv", _cycle())  # parent is a file
