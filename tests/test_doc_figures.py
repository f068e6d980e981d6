"""The figures README.md and docs/tutorial.md state are generated from the committed outputs
(bench/doc_figures.py), so a stated time, speed or count cannot drift from its run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = ("README.md", "docs/tutorial.md")


def test_the_documents_figures_are_what_the_script_makes_of_the_outputs(tmp_path: Path) -> None:
    subprocess.run([sys.executable, str(ROOT / "bench" / "doc_figures.py"),
                    str(ROOT / "bench" / "results"), "--out", str(tmp_path)],
                   check=True, capture_output=True, text=True, timeout=120)
    for doc in DOCUMENTS:
        generated = (tmp_path / doc).read_text(encoding="utf-8")
        committed = (ROOT / doc).read_text(encoding="utf-8")
        assert committed == generated, f"{doc} is stale: run python bench/doc_figures.py"


@pytest.mark.parametrize("doc", DOCUMENTS)
def test_every_figure_span_names_a_declared_figure(doc: str) -> None:
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        import doc_figures
    finally:
        sys.path.remove(str(ROOT / "bench"))
    names = doc_figures._SPAN.findall((ROOT / doc).read_text(encoding="utf-8"))
    assert names, f"{doc} states no generated figure"
    assert {n for _, n, _, _ in names} <= set(doc_figures.FIGURES)
