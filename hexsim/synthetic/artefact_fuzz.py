"""Mutations of the golden artefact, for fuzzing ``hexrun.artefact.reader.load`` (issue 6, §1).

Each mutation writes one damaged copy of the current schema's golden file
(``tests/data/golden_v<major>.<minor>.h5``) and returns a short description. Mutations draw
every choice from a :class:`.draw.Draw`: numpy's generator in ``bench/reliability.py`` (case
``i`` of seed ``s`` is reproducible on its own), Hypothesis in ``tests/test_fuzz_artefact.py``
(which shrinks a failing case).

Families:

- bytes: bit flips anywhere, inside a dataset's stored chunk, or in the metadata between
  chunks; truncation; overwriting with junk; inserting or deleting bytes; appending junk;
  a file of junk (with or without the HDF5 signature);
- h5py edits: attributes set to values of the wrong type, size or content, or deleted;
  count attributes set to absurd values; datasets resized, reshaped, declared but never
  written (up to 10^12 rows), compressed, retyped, or with NaN / inf / out-of-range values
  (with a recomputed sha256, so the later checks are reached, or a stale one); objects
  deleted, replaced, linked (soft, external, hard), virtual or external datasets.

:func:`outcome` loads a file and names what happened: ``loaded``, the class name of a
:class:`hexrun.errors.HexstabError`, or ``foreign:<class>`` for anything else (a bug).
"""

from __future__ import annotations

import traceback
import warnings
from collections.abc import Callable
from pathlib import Path

from hexsim.synthetic.artefact_edits import (
    counts,
    delete_attribute,
    resize,
    retype,
    set_attribute,
    structure,
    values,
)
from hexsim.synthetic.draw import Draw, RngDraw, pick
from hexsim.synthetic.golden import Golden

SIGNATURE = b"\x89HDF\r\n\x1a\n"
__all__ = ["MUTATIONS", "Draw", "Golden", "RngDraw", "mutate", "outcome"]


# --------------------------------------------------------------------------- bytes
def _flip_at(data: bytes, positions: list[int], draw: Draw) -> bytes:
    b = bytearray(data)
    for k in positions:
        b[k] ^= 1 << draw.integer(0, 7)
    return bytes(b)


def flip(draw: Draw, g: Golden, out: Path) -> str:
    positions = [draw.integer(0, len(g.data) - 1) for _ in range(draw.integer(1, 8))]
    out.write_bytes(_flip_at(g.data, positions, draw))
    return f"flip bits at {positions}"


def flip_data(draw: Draw, g: Golden, out: Path) -> str:
    name, offset, size = pick(draw, g.chunks)
    k = offset + draw.integer(0, size - 1)  # the data or its fletcher32 checksum
    out.write_bytes(_flip_at(g.data, [k], draw))
    return f"flip a bit in /{name} at byte {k}"


def flip_meta(draw: Draw, g: Golden, out: Path) -> str:
    start, stop = pick(draw, g.metadata_spans())
    positions = [draw.integer(start, stop - 1) for _ in range(draw.integer(1, 4))]
    out.write_bytes(_flip_at(g.data, positions, draw))
    return f"flip metadata bits at {positions}"


def truncate(draw: Draw, g: Golden, out: Path) -> str:
    n = draw.integer(0, len(g.data) - 1)
    out.write_bytes(g.data[:n])
    return f"truncate to {n} bytes"


def overwrite(draw: Draw, g: Golden, out: Path) -> str:
    k, n = draw.integer(0, len(g.data) - 1), draw.integer(1, 256)
    fill = pick(draw, ("junk", "zeros", "ones"))
    junk = draw.raw(n) if fill == "junk" else (b"\0" if fill == "zeros" else b"\xff") * n
    out.write_bytes(g.data[:k] + junk + g.data[k + n:])
    return f"overwrite {n} bytes at {k} with {fill}"


def shift(draw: Draw, g: Golden, out: Path) -> str:
    k, n = draw.integer(0, len(g.data) - 1), draw.integer(1, 64)
    if draw.integer(0, 1):
        out.write_bytes(g.data[:k] + draw.raw(n) + g.data[k:])
        return f"insert {n} bytes at {k}"
    out.write_bytes(g.data[:k] + g.data[k + n:])
    return f"delete {n} bytes at {k}"


def append(draw: Draw, g: Golden, out: Path) -> str:
    n = draw.integer(1, 4096)
    out.write_bytes(g.data + draw.raw(n))
    return f"append {n} junk bytes"


def junk_file(draw: Draw, g: Golden, out: Path) -> str:
    head = pick(draw, ("none", "signature", "golden"))
    prefix = {"none": b"", "signature": SIGNATURE,
              "golden": g.data[:draw.integer(8, 4096)]}[head]
    out.write_bytes(prefix + draw.raw(draw.integer(0, 4096)))
    return f"junk file ({head} prefix)"


MUTATIONS: dict[str, Callable[[Draw, Golden, Path], str]] = {
    "flip": flip, "flip_data": flip_data, "flip_meta": flip_meta, "truncate": truncate,
    "overwrite": overwrite, "shift": shift, "append": append, "junk_file": junk_file,
    "set_attribute": set_attribute, "delete_attribute": delete_attribute, "counts": counts,
    "resize": resize, "retype": retype, "values": values, "structure": structure,
}


def mutate(draw: Draw, g: Golden, out: Path) -> tuple[str, str, str]:
    """Write one mutated copy of ``g`` to ``out``; returns (family, description,
    check_points to load it with)."""
    family = pick(draw, tuple(MUTATIONS))
    description = MUTATIONS[family](draw, g, out)
    return family, description, pick(draw, ("none", "sample", "sample", "all"))


def outcome(path: Path, check_points: str = "sample") -> tuple[str, str]:
    """("loaded" | an error class name | "foreign:<class>", detail) of loading ``path``;
    warnings count as errors (``foreign:RuntimeWarning``...), as in the test suite."""
    from hexrun.artefact.reader import load
    from hexrun.errors import HexstabError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a warning is a line on stderr: a failure too
            load(path, check_points=check_points)
    except HexstabError as exc:
        if "\n" in str(exc):
            return "foreign:MultiLineMessage", str(exc)[:300]
        return type(exc).__name__, str(exc)[:300]
    except BaseException as exc:  # the fuzz target: nothing else may escape
        if isinstance(exc, KeyboardInterrupt):
            raise
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return (f"foreign:{type(exc).__name__}",
                f"{exc!s:.200} at {Path(where.filename).name}:{where.lineno}")
    return "loaded", ""
