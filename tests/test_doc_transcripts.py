"""The README's and the tutorial's transcripts are what the commands print today.

Each ```console block of README.md and docs/tutorial.md is run as a newcomer would, from a
scratch folder holding the repository's ``configs/`` (``.venv/bin/`` stands for this
interpreter's folder; ``pip install`` lines are skipped: the test environment has every
extra), and its output must match the block line by line: a ``...`` line stands for any
number of lines, and ``...`` inside a line for any text (a long line cut). Wall times,
rates and timestamps are masked, and nothing else: every count, simulated time and decision
must be as written. A ```python block followed by a ```console block without commands is a
script and its output; ``>>>`` blocks are doctests. The README's blocks run after its
set-up command 1 (the build), in order, sharing one folder, as do the tutorial's.
"""

from __future__ import annotations

import doctest
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

# Wall-clock figures a transcript shows but cannot promise: "in 3.0 s", "14,300 nodes/s",
# an ISO timestamp. Simulated times ("detected at 3.486 s") are not masked.
_MASKS = (
    (re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ"), "<when>"),
    (re.compile(r"\bin \d[\d,.]* s\b"), "in <wall> s"),
    (re.compile(r"\b\d[\d,.]* nodes/s\b"), "<rate> nodes/s"),
)


def _mask(line: str, folder: Path) -> str:
    line = line.rstrip().replace(str(folder), "<repo>")
    for pattern, repl in _MASKS:
        line = pattern.sub(repl, line)
    return line


@dataclass
class Block:
    """One fenced block of a markdown file: its language, text and first line number."""

    lang: str
    text: str
    line: int


def blocks(path: Path) -> list[Block]:
    """Every fenced block of ``path``, in order."""
    out: list[Block] = []
    lang, start, body = None, 0, []
    for i, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if raw.startswith("```"):
            if lang is None:
                lang, start, body = raw[3:].strip(), i, []
            else:
                out.append(Block(lang, "\n".join(body), start))
                lang = None
        elif lang is not None:
            body.append(raw)
    return out


@dataclass
class Step:
    """A command (or a script) and the output lines the document shows for it."""

    where: str
    command: str | None
    script: str | None
    expected: list[str]


def steps(path: Path) -> list[Step]:
    """The runnable steps of a document (see the module docstring for the rules)."""
    found: list[Step] = []
    bs = blocks(path)
    for k, b in enumerate(bs):
        where = f"{path.relative_to(ROOT)}:{b.line}"
        if b.lang == "console":
            lines = b.text.splitlines()
            if not any(ln.startswith("$ ") for ln in lines):
                continue  # the output of the python block before it
            current: Step | None = None
            for ln in lines:
                if ln.startswith("$ "):
                    current = Step(where, ln[2:], None, [])
                    found.append(current)
                elif current is not None:
                    current.expected.append(ln)
        elif b.lang == "python" and k + 1 < len(bs) and bs[k + 1].lang == "console" \
                and not any(ln.startswith("$ ") for ln in bs[k + 1].text.splitlines()):
            found.append(Step(where, None, b.text, bs[k + 1].text.splitlines()))
    return [s for s in found if s.command is None or "pip install" not in s.command]


def matches(expected: list[str], actual: list[str]) -> bool:
    """``actual`` against ``expected``, where a ``...`` line matches any lines and ``...``
    inside a line any text (backtracking; the lists are short)."""
    if not expected:
        return not actual
    if expected[0] == "...":
        return any(matches(expected[1:], actual[i:]) for i in range(len(actual) + 1))
    pattern = ".*".join(re.escape(part) for part in expected[0].split("..."))
    return bool(actual) and re.fullmatch(pattern, actual[0]) is not None \
        and matches(expected[1:], actual[1:])


def _scratch(tmp_path: Path) -> Path:
    folder = tmp_path / "repo"
    folder.mkdir()
    shutil.copytree(ROOT / "configs", folder / "configs")
    return folder


def run(step: Step, folder: Path) -> list[str]:
    """Run a step in ``folder``; its output lines (standard output and error, in the order
    printed), masked."""
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
           "COLUMNS": "100"}
    if step.command is not None:
        command = step.command.replace(".venv/bin/", f"{BIN}/")
        done = subprocess.run(["bash", "-o", "pipefail", "-c", command], cwd=folder, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=900, check=False)
    else:
        done = subprocess.run([sys.executable, "-c", step.script], cwd=folder, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=300, check=False)
    assert done.returncode == 0, f"{step.where}: {step.command or 'script'} failed:\n" \
                                 f"{done.stdout}"
    return [_mask(ln, folder) for ln in done.stdout.splitlines()]


def _check(step: Step, folder: Path) -> None:
    actual = run(step, folder)
    expected = [_mask(ln, folder) for ln in step.expected]
    assert matches(expected, actual), (
        f"{step.where}: the transcript no longer matches {step.command or 'the script'}\n"
        "--- written:\n" + "\n".join(expected) + "\n--- printed:\n" + "\n".join(actual))


def _setup_build(folder: Path) -> None:
    """README set-up command 1's build (its install is this environment)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    build = re.search(r"\.venv/bin/hexcache build [^\n`]+", readme)
    assert build, "README set-up command 1 has no hexcache build"
    run(Step("README set-up", build.group(0), None, []), folder)


def test_every_document_has_runnable_transcripts() -> None:
    for doc in ("README.md", "docs/tutorial.md"):
        assert len(steps(ROOT / doc)) >= 3, doc


def test_the_matcher_needs_every_line() -> None:
    assert matches(["a", "...", "c"], ["a", "b", "b", "c"])
    assert not matches(["a", "...", "c"], ["a", "b"])
    assert not matches(["a"], ["a", "b"])
    assert matches(["ab...)"], ["abc)"]) and not matches(["ab...)"], ["ac)"])
    line = "built 1 in 2 trees in 3.0 s (the forest in 2.10 s: 14,300 nodes/s)"
    assert _mask(line, Path("/x")) == \
        "built 1 in 2 trees in <wall> s (the forest in <wall> s: <rate> nodes/s)"
    assert _mask("detected at   3.486 s", Path("/x")) == "detected at   3.486 s"


def _document(doc: str, tmp_path: Path) -> None:
    folder = _scratch(tmp_path)
    if doc == "README.md":
        _setup_build(folder)
    for step in steps(ROOT / doc):
        _check(step, folder)


def test_the_readme_transcripts(tmp_path: Path) -> None:
    """Every README transcript, the quick protocols included (under a minute on 2 cores)."""
    _document("README.md", tmp_path)


def test_the_tutorial_transcripts(tmp_path: Path) -> None:
    _document("docs/tutorial.md", tmp_path)


def test_the_tutorial_doctest(tmp_path: Path) -> None:
    folder = _scratch(tmp_path)
    text = "\n".join(b.text for b in blocks(ROOT / "docs" / "tutorial.md")
                     if b.lang == "python" and ">>>" in b.text)
    assert text, "the tutorial has no >>> example"
    cwd = Path.cwd()
    os.chdir(folder)
    try:
        test = doctest.DocTestParser().get_doctest(text, {}, "tutorial", "tutorial.md", 0)
        runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
        runner.run(test)
    finally:
        os.chdir(cwd)
    assert runner.failures == 0
