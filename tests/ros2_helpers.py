"""For the tests that need ROS 2: :func:`require_rclpy`."""

from __future__ import annotations

import os
import warnings

import pytest


def require_rclpy() -> None:
    """Skip the calling test module when rclpy is not installed (``pip install -e
    '.[ros2]'``), except under CI, which installs it: there the ImportError fails it. Also
    imports rosidl's generator once with its dependency's DeprecationWarning silenced (lark
    imports the deprecated ``sre_parse``; the suite turns warnings into errors)."""
    try:
        import rclpy  # noqa: F401
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            import rosidl_generator_py  # noqa: F401
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip("rclpy is not installed (pip install -e '.[ros2]')",
                    allow_module_level=True)
