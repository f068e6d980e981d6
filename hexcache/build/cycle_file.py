"""Cycle files: one gait cycle as plain CSV text (recorded by ``hexcache record-cycle``, or
converted from a real robot's joint log).

Format ``hexstab-cycle`` version 1 (MUST / SHOULD / MAY as in RFC 2119)::

    # hexstab-cycle v1
    # period_s=1.0
    phase,time_s,lf_coxa_joint,lf_femur_joint,...,rr_tibia_joint
    0.0,0.0,1.2e-17,0.3677847609,...,-1.5817119263
    0.0025,0.0025,...

1. The file MUST be UTF-8 text (a byte-order mark is tolerated). Lines end in LF or CRLF.
   Blank lines are ignored wherever they appear.
2. The first line MUST be the format line ``# hexstab-cycle v<major>`` (``v<major>.<minor>``
   is also accepted). This reader reads major version 1, any minor; a newer major is
   refused with a request to upgrade hexstab.
3. Comment lines starting with ``#`` MAY follow, before the header. ``# key=value`` lines
   are metadata; the one key defined is ``period_s``, the cycle duration [s] (finite, > 0, at
   most once). Readers MUST ignore other keys and comments without ``=`` (e.g. ``# source=...``).
4. The header row MUST be ``phase,time_s`` followed by one column per joint of the robot,
   each exactly once, named as in the URDF. Joint columns MAY come in any order: readers map
   them by name and return them in the robot's order.
5. Each following line is one sample. Fields are separated by commas, without quoting;
   whitespace around a field is ignored. Every row MUST have as many fields as the header
   and every field MUST be a finite decimal number (no NaN or inf).
   ``phase`` MUST be strictly increasing and lie in [0, 1) (the gait's phase, 0 = tripod 0
   touches down); ``time_s`` [s] MUST be strictly increasing and SHOULD equal
   ``phase * period_s``; joint values are angles [rad].
6. A cycle MUST have at least 8 samples. Samples SHOULD be uniform in phase (k / n).
7. Writers SHOULD print floats at round-trip precision (Python's ``repr``), so that a read
   gives back the written float64 values exactly, and MUST replace the file atomically.

Readers never evaluate the content: fields are parsed with ``float`` only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hexrun.atomic import write_text_atomically
from hexrun.cycle import MIN_SAMPLES, Cycle
from hexrun.errors import CycleError

FORMAT_NAME = "hexstab-cycle"
FORMAT_MAJOR = 1
FORMAT_LINE = f"# {FORMAT_NAME} v{FORMAT_MAJOR}"
PERIOD_KEY = "period_s"
FIXED_COLUMNS = ("phase", "time_s")


def write_cycle(path: str | Path, cycle: Cycle) -> Path:
    """Write ``cycle`` to ``path`` atomically (temporary file in the same folder, then
    ``os.replace``); missing parent folders are created. Returns the path written.

    Raises:
        CycleError: a joint name cannot be written in this format, or the file cannot be written.
    """
    path = Path(path)
    for name in cycle.joint_names:
        if name != name.strip() or any(c in name for c in ",\r\n") or name.startswith("#"):
            raise CycleError(f"joint name {name!r} cannot be written to a cycle file "
                             "(no commas, line breaks, surrounding spaces or leading '#')")
    lines = [FORMAT_LINE]
    if cycle.period is not None:
        lines.append(f"# {PERIOD_KEY}={cycle.period!r}")
    lines.append(",".join((*FIXED_COLUMNS, *cycle.joint_names)))
    rows = np.column_stack([cycle.phase, cycle.time, cycle.q]).tolist()  # python floats
    lines.extend(",".join(map(repr, row)) for row in rows)
    text = "\n".join(lines) + "\n"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomically(path, text)
    except OSError as exc:
        raise CycleError(f"{path}: cannot write cycle file ({exc.strerror or exc})") from exc
    return path


def is_cycle_file(path: str | Path) -> bool:
    """Whether the file at ``path`` starts with a cycle file's format line (any version):
    what ``hexcache record-cycle`` may replace. Never raises."""
    try:
        with Path(path).open("rb") as f:
            return f.readline().startswith(f"# {FORMAT_NAME} v".encode())
    except OSError:
        return False


def read_cycle(path: str | Path, expected_joint_names: Sequence[str]) -> Cycle:
    """Read and validate a cycle file (see the module docstring for the format).

    Args:
        path: the file.
        expected_joint_names: the robot's joint names; q columns are returned in this order.

    Raises:
        CycleError: one line naming the file, and the line and column where it applies.
    """
    path = Path(path)
    expected = tuple(expected_joint_names)
    if not expected or len(set(expected)) != len(expected):
        raise CycleError(f"{path}: expected_joint_names must be non-empty and without repeats, "
                         f"got {expected!r}")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise CycleError(f"{path}: not a UTF-8 text cycle file ({exc.reason} at byte "
                         f"{exc.start})") from exc
    except OSError as exc:
        raise CycleError(f"{path}: cannot read cycle file ({exc.strerror or exc})") from exc
    return _parse(str(path), text.splitlines(), expected)


# --------------------------------------------------------------------------- parsing
def _parse(src: str, lines: list[str], expected: tuple[str, ...]) -> Cycle:
    numbered = [(i, line.strip()) for i, line in enumerate(lines, start=1) if line.strip()]
    if not numbered:
        raise CycleError(f"{src}: empty file; expected the format line '{FORMAT_LINE}'")
    _check_format_line(src, *numbered[0])
    period: float | None = None
    k = 1
    while k < len(numbered) and numbered[k][1].startswith("#"):
        lineno, line = numbered[k]
        key, sep, value = line[1:].partition("=")
        if sep and key.strip() == PERIOD_KEY:
            if period is not None:
                raise CycleError(f"{src}:{lineno}: '{PERIOD_KEY}' given twice")
            period = _period(src, lineno, value.strip())
        k += 1
    if k == len(numbered):
        raise CycleError(f"{src}: no header row; expected "
                         f"'{','.join((*FIXED_COLUMNS, *expected))}'")
    header_line, header = numbered[k]
    order = _joint_order(src, header_line, header, expected)
    width = len(FIXED_COLUMNS) + len(expected)
    columns = (*FIXED_COLUMNS, *header.split(",")[len(FIXED_COLUMNS):])
    rows: list[list[float]] = []
    for lineno, line in numbered[k + 1:]:
        rows.append(_row(src, lineno, line, width, [c.strip() for c in columns], rows))
    if len(rows) < MIN_SAMPLES:
        raise CycleError(f"{src}: {len(rows)} samples; a cycle needs at least {MIN_SAMPLES}")
    data = np.array(rows)  # (n, 2 + nq)
    try:
        return Cycle(phase=data[:, 0], time=data[:, 1], q=data[:, 2:][:, order],
                     joint_names=expected, period=period)
    except CycleError as exc:
        raise CycleError(f"{src}: {exc}") from exc


def _check_format_line(src: str, lineno: int, line: str) -> None:
    prefix = f"# {FORMAT_NAME} v"
    if not line.startswith(prefix):
        raise CycleError(f"{src}:{lineno}: not a cycle file: expected the format line "
                         f"'{FORMAT_LINE}', found {line[:60]!r}")
    version = line[len(prefix):].strip()
    major, _, minor = version.partition(".")
    if not (major.isdigit() and (not minor or minor.isdigit())):
        raise CycleError(f"{src}:{lineno}: unreadable format version {version!r}; "
                         f"expected e.g. '{FORMAT_LINE}'")
    if int(major) > FORMAT_MAJOR:
        raise CycleError(f"{src}:{lineno}: cycle file format v{version} is newer than this "
                         f"hexstab reads (v{FORMAT_MAJOR}); upgrade hexstab")
    if int(major) < FORMAT_MAJOR:
        raise CycleError(f"{src}:{lineno}: cycle file format v{version} is not supported "
                         f"(this hexstab reads v{FORMAT_MAJOR}); record the cycle again")


def _period(src: str, lineno: int, value: str) -> float:
    try:
        period = float(value)
    except ValueError:
        period = math.nan
    if not (math.isfinite(period) and period > 0):
        raise CycleError(f"{src}:{lineno}: '{PERIOD_KEY}={value}' must be a finite number > 0 [s]")
    return period


def _joint_order(src: str, lineno: int, header: str, expected: tuple[str, ...]) -> list[int]:
    """Index into the file's joint columns for each expected joint."""
    names = [c.strip() for c in header.split(",")]
    want = f"'{','.join(FIXED_COLUMNS)}' followed by the joints {', '.join(expected)}"
    if tuple(names[:len(FIXED_COLUMNS)]) != FIXED_COLUMNS:
        raise CycleError(f"{src}:{lineno}: header must start with {want}; "
                         f"found {','.join(names[:len(FIXED_COLUMNS)])!r}")
    joints = names[len(FIXED_COLUMNS):]
    for col, name in enumerate(joints, start=len(FIXED_COLUMNS) + 1):
        if name not in expected:
            raise CycleError(f"{src}:{lineno}:{col}: unknown column {name!r}; expected {want}")
        if joints.index(name) != col - len(FIXED_COLUMNS) - 1:
            raise CycleError(f"{src}:{lineno}:{col}: joint {name!r} appears twice")
    missing = [name for name in expected if name not in joints]
    if missing:
        raise CycleError(f"{src}:{lineno}: header lacks joints {', '.join(missing)}; "
                         f"expected {want}")
    return [joints.index(name) for name in expected]


def _row(src: str, lineno: int, line: str, width: int, columns: list[str],
         previous: list[list[float]]) -> list[float]:
    if line.startswith("#"):
        raise CycleError(f"{src}:{lineno}: comment after the header row; comments go before it")
    fields = line.split(",")
    if len(fields) != width:
        raise CycleError(f"{src}:{lineno}: {len(fields)} fields, the header has {width}")
    row = []
    for col, (field, name) in enumerate(zip(fields, columns, strict=True), start=1):
        try:
            value = float(field)
        except ValueError:
            raise CycleError(f"{src}:{lineno}:{col}: column '{name}': {field.strip()!r} is not "
                             "a number") from None
        if not math.isfinite(value):
            raise CycleError(f"{src}:{lineno}:{col}: column '{name}': {field.strip()!r} is not "
                             "finite")
        row.append(value)
    phase, time = row[0], row[1]
    if not 0.0 <= phase < 1.0:
        raise CycleError(f"{src}:{lineno}:1: phase {phase!r} is outside [0, 1)")
    if previous and phase <= previous[-1][0]:
        raise CycleError(f"{src}:{lineno}:1: phase {phase!r} does not increase (previous "
                         f"{previous[-1][0]!r})")
    if previous and time <= previous[-1][1]:
        raise CycleError(f"{src}:{lineno}:2: time_s {time!r} does not increase (previous "
                         f"{previous[-1][1]!r})")
    return row
