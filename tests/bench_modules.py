"""Load the benchmark scripts' helper modules (``bench/`` is not a package) for the tests."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Any

BENCH = Path(__file__).resolve().parents[1] / "bench"


def bench_module(name: str) -> Any:
    """``bench/<name>.py`` as a module, loaded once per process."""
    if name in sys.modules:
        return sys.modules[name]
    if str(BENCH) not in sys.path:  # the scripts import their siblings (_common)
        sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[name] = module  # dataclasses resolve their module by name
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module
