"""Output paths of the hexcache commands, and what keeps them from destroying anything: an
output is never one of the command's inputs; an existing file is replaced only by one of its own
kind; a folder holding another command's results (its manifest, :data:`MANIFEST`, says whose)
or files the command would overwrite is used only with ``--force``; a missing folder is made,
checked writable before work starts, and removed again when the command fails."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from hexrun.atomic import atomic_path
from hexrun.errors import HexstabError


class OutputError(HexstabError):
    """An output file or folder cannot be written."""


def prepare_folder(folder: Path, *, what: str = "") -> Path:
    """Make ``folder`` (and its parents) if missing and check it is writable; returns it.

    Args:
        folder: the folder.
        what: the output it is for, named first in errors (default: the folder).

    Raises:
        OutputError: it is a file, cannot be made, or cannot be written to.
    """
    head = f"cannot write {what or folder}"
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{head}: {folder} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{head}: cannot make folder {folder} ({exc.strerror or exc})"
                          ) from exc
    try:  # by trying: os.access says yes to root, and knows nothing of ACLs or quotas
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".hexcache.", suffix=".probe"):
            pass
    except OSError as exc:
        raise OutputError(f"{head}: folder {folder} is not writable ({exc.strerror or exc})"
                          ) from exc
    return folder


def prepare_file(out: Path) -> Path:
    """Make the folder of output file ``out`` if missing and check it is writable.

    Raises:
        OutputError: ``out`` is a folder, or its folder cannot be made or written to.
    """
    if out.is_dir():
        raise OutputError(f"cannot write {out}: it is a folder")
    prepare_folder(out.absolute().parent, what=str(out))
    return out


@contextmanager
def atomic_output(out: Path) -> Iterator[Path]:
    """A temporary path in ``out``'s folder to write to; moved onto ``out`` (``os.replace``)
    when the block ends normally, removed otherwise, so ``out`` is old or complete.

    Raises:
        OutputError: the temporary file cannot be made or moved into place.
    """
    try:
        with atomic_path(out) as tmp:
            yield tmp
    except OSError as exc:
        raise OutputError(f"cannot write {out} ({exc.strerror or exc})") from exc


MANIFEST = "hexstab-output.json"
"""The file a folder-writing command (experiment, replay) leaves in its output folder: which
command wrote the folder, and the files it wrote."""


def same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` are one file or folder (symbolic links, relative paths and
    hard links resolved)."""
    try:
        return a.samefile(b)
    except OSError:  # one of them does not exist
        return a.resolve() == b.resolve()


def refuse_inputs(out: Path, inputs: Mapping[str, Path | None], *, option: str = "--out") -> None:
    """An :class:`OutputError` if ``out`` is one of ``inputs`` (what -> path).

    Raises:
        OutputError: naming the option, the path and which input it is.
    """
    for what, path in inputs.items():
        if path is not None and same_file(out, Path(path)):
            raise OutputError(f"{option} {out} is the {what} this command reads; "
                              "choose another path")


def is_png(path: Path) -> bool:
    """Whether the file at ``path`` starts with the PNG signature. Never raises."""
    try:
        with path.open("rb") as f:
            return f.read(8) == b"\x89PNG\r\n\x1a\n"
    except OSError:
        return False


def check_output_file(out: Path, inputs: Mapping[str, Path | None], *, kind: str,
                      is_kind: Callable[[Path], bool], option: str = "--out") -> Path:
    """Refuse an output file that is an input, or an existing file not of ``kind`` (a file
    of its kind may be replaced: the writers replace atomically); returns ``out``.

    Raises:
        OutputError: one line naming the option and why.
    """
    refuse_inputs(out, inputs, option=option)
    if out.is_file() and not is_kind(out):
        raise OutputError(f"{option} {out} exists and is not {kind}, so it is not replaced; "
                          "choose another path (or remove that file)")
    return out


def check_output_folder(folder: Path, command: str, writes: Iterable[str], *,
                        signature: Iterable[str], inputs: Mapping[str, Path | None],
                        force: bool) -> Path:
    """Refuse an output folder that is an input, or, without ``force``, one holding another
    command's results or files this ``command`` would overwrite (``writes``) that are not
    its own results. A folder is a command's when its :data:`MANIFEST` says so, or (folders
    written before there was one) when it holds one of ``signature``, files only that
    command writes. Returns ``folder``.

    Raises:
        OutputError: one line naming ``--out``, whose results are there and ``--force``.
    """
    refuse_inputs(folder, inputs)
    if not folder.is_dir():
        return folder
    owner = _owner(folder, command, tuple(signature))
    if force or owner == command:
        return folder
    if owner is not None:
        whose = "another command's" if owner == "?" else f"'hexcache {owner}'"
        raise OutputError(f"--out {folder} holds the results of {whose} ({MANIFEST}); "
                          "choose another folder, or add --force to overwrite them")
    clash = [name for name in writes if (folder / name).exists()]
    if clash:
        raise OutputError(f"--out {folder} holds {', '.join(clash)}, not written by "
                          f"'hexcache {command}'; choose another folder, or add --force to "
                          "overwrite them")
    return folder


def _owner(folder: Path, command: str, signature: tuple[str, ...]) -> str | None:
    """The command whose results ``folder`` holds: its manifest's ("?" when it cannot be
    read), else ``command`` when one of ``signature`` is there, else None."""
    manifest = folder / MANIFEST
    if manifest.exists():
        try:
            return str(json.loads(manifest.read_text(encoding="utf-8"))["command"])
        except (OSError, ValueError, KeyError, TypeError):
            return "?"
    return command if any((folder / name).exists() for name in signature) else None


def write_manifest(folder: Path, command: str, files: Iterable[Path], *,
                   creator: str) -> Path:
    """Write ``folder``'s :data:`MANIFEST` (atomically): the command and the files written
    (relative to ``folder``).

    Raises:
        OutputError: it cannot be written.
    """
    names = sorted({Path(os.path.relpath(Path(p).absolute(), folder.absolute())).as_posix()
                    for p in files})
    text = json.dumps({"format": "hexstab-output", "command": command, "creator": creator,
                       "files": names}, indent=2) + "\n"
    out = folder / MANIFEST
    with atomic_output(out) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return out


@contextmanager
def removed_on_failure(folder: Path) -> Iterator[Path]:
    """``folder``; when the block fails (an exception, Ctrl-C), the folders it made there
    (``folder`` and any missing parents, if they were missing at the start) are removed
    again, with whatever the block wrote into them."""
    folder = folder.absolute()
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        yield folder
    except BaseException:
        if missing:
            shutil.rmtree(missing[-1], ignore_errors=True)
        raise
