"""Atomic file writing, the one helper every writer of hexstab uses: write to a temporary file
beside the destination, sync it, give it the destination's permissions (an existing file's, or
what ``open`` would give under the umask), and move it into place with ``os.replace``, so a
reader sees the old file or the complete new one, never a part."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path in ``path``'s folder to write to (named ``.NAME.*.tmp.SUFFIX``, so
    tools that go by the suffix still see it); moved onto ``path`` when the block ends
    normally, removed otherwise. The folder must exist.

    Raises:
        OSError: the temporary file cannot be made, synced or moved into place (it is
            removed then; ``path`` is untouched).
    """
    path = Path(path)
    folder = path.absolute().parent
    fd, name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with tmp.open("rb+") as f:  # durable before it is visible
            os.fsync(f.fileno())
        tmp.chmod(output_mode(path))  # mkstemp makes 0600
        tmp.replace(path)
        _fsync_folder(folder)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


def write_text_atomically(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically; returns ``path``.

    Raises:
        OSError: as :func:`atomic_path`.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8", newline="\n")
    return Path(path)


def output_mode(path: str | Path) -> int:
    """The permissions a file written to ``path`` gets: those of the file already there,
    otherwise what ``open`` gives a new file (0666 less the umask)."""
    with contextlib.suppress(OSError):
        return Path(path).stat().st_mode & 0o7777
    return 0o666 & ~_umask()


def _umask() -> int:
    """The process's umask, read without changing it (``os.umask`` would, for every thread)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    old = os.umask(0o022)  # no /proc (not Linux): read it by setting it back at once
    os.umask(old)
    return old


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable (best effort: not every platform can open a folder)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
