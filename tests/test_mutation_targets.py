"""bench/mutation_targets.toml stays true to the code: every target's module and test files
exist, and every mutant it lists as equivalent names a line the module still has (a line
that changed must be judged again)."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_target_and_equivalent_mutant_names_what_exists() -> None:
    targets = tomllib.loads((ROOT / "bench" / "mutation_targets.toml").read_text(
        encoding="utf-8"))["target"]
    assert targets
    for name, target in targets.items():
        module = ROOT / target["module"]
        assert module.is_file(), name
        assert target["tests"] and all((ROOT / t).is_file() for t in target["tests"]), name
        lines = {line.strip() for line in module.read_text(encoding="utf-8").splitlines()}
        for eq in target.get("equivalent", []):
            assert eq["line"] in lines, (name, eq["line"])
            assert eq["operator"] and len(eq["why"]) > 40, (name, eq["operator"])
