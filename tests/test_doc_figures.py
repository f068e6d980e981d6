"""The figures README.md and the docs state are generated from the committed outputs
(bench/doc_figures.py), so a stated time, speed or count cannot drift from its run. Each
document is checked on its own (``--only``), so one whose source is missing fails alone."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
try:
    import doc_figures
finally:
    sys.path.remove(str(ROOT / "bench"))

DOCUMENTS = doc_figures.DOCUMENTS
# documents that state no measured figure at all (each span would be a figure)
WITHOUT_FIGURES = {"docs/frames.md", "docs/artefact-format.md", "docs/bags.md"}


@pytest.mark.parametrize("doc", DOCUMENTS)
def test_the_documents_figures_are_what_the_script_makes_of_the_outputs(
        doc: str, tmp_path: Path) -> None:
    subprocess.run([sys.executable, str(ROOT / "bench" / "doc_figures.py"),
                    str(ROOT / "bench" / "results"), "--out", str(tmp_path), "--only", doc],
                   check=True, capture_output=True, text=True, timeout=120)
    generated = (tmp_path / doc).read_text(encoding="utf-8")
    committed = (ROOT / doc).read_text(encoding="utf-8")
    assert committed == generated, f"{doc} is stale: run python bench/doc_figures.py"


@pytest.mark.parametrize("doc", DOCUMENTS)
def test_every_figure_span_names_a_declared_figure(doc: str) -> None:
    names = doc_figures._SPAN.findall((ROOT / doc).read_text(encoding="utf-8"))
    if doc in WITHOUT_FIGURES:
        return
    assert names, f"{doc} states no generated figure"
    assert {n for _, n, _, _ in names} <= set(doc_figures.FIGURES)


@pytest.mark.parametrize("doc", DOCUMENTS)
def test_no_line_starts_with_an_inline_span(doc: str) -> None:
    """A line starting with ``<!--`` is an HTML block in Markdown: it would cut its paragraph
    (or list item) and show its text raw. So a tag starts a line only alone on it."""
    for n, line in enumerate((ROOT / doc).read_text(encoding="utf-8").splitlines(), 1):
        s = line.strip()
        if s.startswith(("<!-- fig ", "<!-- /fig")):
            assert re.fullmatch(r"<!-- (fig [\w.]+|/fig) -->", s), f"{doc}:{n}: {line}"


def test_only_refuses_a_document_without_figures(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(ROOT / "bench" / "doc_figures.py"), "--out",
                           str(tmp_path), "--only", "docs/nothing.md"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and "docs/nothing.md" in done.stderr


def _cells(table: str) -> list[list[str]]:
    """The body rows of a markdown table, their cells after the first (the label)."""
    rows = [line.strip("|").split("|") for line in table.splitlines() if line.startswith("|")]
    return [[c.strip() for c in r[1:]] for r in rows[2:]]


def test_the_randomised_table_is_the_runs_own_report() -> None:
    """results.md's randomised table, made from distributions.json, has the cells hexsim's own
    report of that run (randomised.md) has: the generator reads the output as hexsim does."""
    sources = doc_figures.load_sources(ROOT / "bench" / "results")
    ours = _cells(doc_figures.FIGURES["results.random_table"](sources))
    report = (ROOT / "docs" / "experiment" / "randomised" / "randomised.md").read_text(
        encoding="utf-8")
    first = report[report.index("| condition |"):].split("\n\n")[0]  # its first table
    assert ours and ours == _cells(first)
