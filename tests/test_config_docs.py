"""docs/config.md's tables are the keys' declarations, rendered (they cannot drift): every
table of hexrun's and hexsim's, with key, unit, default, bounds and meaning.

``python tests/test_config_docs.py`` rewrites the page's tables after a declaration changed."""

from __future__ import annotations

import re
from pathlib import Path

from hexrun.config import TABLE_PARAMS
from hexrun.config.docs import BEGIN, END, markdown_table, with_tables

PAGE = Path(__file__).resolve().parents[1] / "docs" / "config.md"


def generated_tables() -> dict[str, str]:
    """Marker name -> the markdown table, for every declared table."""
    from hexsim.experiment.settings import WORLD_TABLES

    tables = {f"[{name}]": markdown_table(params) for name, params in TABLE_PARAMS.items()}
    for part in WORLD_TABLES:
        name = part.table.replace(".*", ".NAME")
        tables[f"[{name}] {part.title}"] = markdown_table(part.params)
    return tables


def test_the_page_holds_exactly_the_generated_tables() -> None:
    page = PAGE.read_text(encoding="utf-8")
    assert with_tables(page, generated_tables()) == page, (
        "docs/config.md's tables differ from the declarations: "
        "run `python tests/test_config_docs.py`")
    outside = re.sub(re.escape(BEGIN).replace(re.escape("{name}"), ".+?") + ".*?"
                     + re.escape(END), "", page, flags=re.S)
    assert not [line for line in outside.splitlines() if line.startswith("|")], (
        "a table in docs/config.md that is not generated")


def test_every_row_has_a_unit_default_bounds_and_meaning() -> None:
    for name, table in generated_tables().items():
        for row in table.splitlines()[2:]:
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", row)[1:-1]]
            assert len(cells) >= 5 and all(cells[:5]), (name, row)


if __name__ == "__main__":
    PAGE.write_text(with_tables(PAGE.read_text(encoding="utf-8"), generated_tables()),
                    encoding="utf-8")


def test_runtime_md_states_the_declared_defaults() -> None:
    """docs/runtime.md's "how to choose" table names declared ``[runtime]`` keys with their
    declared defaults (it explains them; docs/config.md lists them all)."""
    from hexrun.config import RUNTIME_PARAMS
    from hexrun.config.docs import default_text

    declared = {p.key: default_text(p) for p in RUNTIME_PARAMS}
    page = (PAGE.parent / "runtime.md").read_text(encoding="utf-8")
    section = page.split("## Parameters (`[runtime]` in the config)", 1)[1].split("\n## ", 1)[0]
    seen = set()
    for row in section.splitlines()[4:]:
        if not row.startswith("| `"):
            continue
        keys_cell, default_cell = (c.strip() for c in row.split("|")[1:3])
        keys = [k.strip(" `") for k in keys_cell.split(",")]
        defaults = [d.strip(" `").removesuffix(" s") for d in default_cell.split(",")]
        assert len(keys) == len(defaults), row
        for key, shown in zip(keys, defaults, strict=True):
            assert key in declared, key
            try:
                assert float(shown) == float(declared[key]), key
            except ValueError:
                assert shown == declared[key], key
            seen.add(key)
    assert len(seen) > 20  # the table was found and read
