"""docs/ros2.md's parameter tables are the node's declarations, rendered
(:func:`hexrun.ros.parameters.parameter_tables`), and its example parameter file holds only
parameters the node declares. No rclpy needed.

``python tests/test_ros_docs.py`` rewrites the page's tables after a declaration changed."""

from __future__ import annotations

import re
from pathlib import Path

from hexrun.config.docs import with_tables
from hexrun.ros.parameters import NODE_PARAMS, RUNTIME_PREFIX, parameter_tables, runtime_shown

PAGE = Path(__file__).resolve().parents[1] / "docs" / "ros2.md"


def test_the_page_holds_exactly_the_generated_parameter_tables() -> None:
    page = PAGE.read_text(encoding="utf-8")
    assert with_tables(page, parameter_tables()) == page, (
        "docs/ros2.md's parameter tables differ from hexrun/ros/parameters.py: "
        "run `python tests/test_ros_docs.py`")


def test_every_runtime_key_is_a_node_parameter_and_the_page_says_nothing_is_untested() -> None:
    from hexrun.config import RUNTIME_PARAMS

    assert set(runtime_shown()) == {RUNTIME_PREFIX + p.key for p in RUNTIME_PARAMS}
    page = PAGE.read_text(encoding="utf-8").lower()
    assert "untested" not in page and "has not been run" not in page


def test_the_example_parameter_file_names_declared_parameters() -> None:
    text = (PAGE.parent / "ros2" / "hexstab.yaml").read_text(encoding="utf-8")
    keys = re.findall(r"^ {4}(\w+):", text, flags=re.M)
    nested = re.findall(r"^ {6}(\w+):", text, flags=re.M)
    declared = {p.key for p in NODE_PARAMS}
    assert keys and set(keys) - {"runtime"} <= declared
    assert nested and {RUNTIME_PREFIX + k for k in nested} <= set(runtime_shown())


if __name__ == "__main__":
    PAGE.write_text(with_tables(PAGE.read_text(encoding="utf-8"), parameter_tables()),
                    encoding="utf-8")
