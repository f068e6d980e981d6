"""hexrun's compiled kernels (numba, optional), one copy for the robot and the offline build:
:mod:`hexrun.kernels.stable` (M_stable membership of a state and an edge, which hexcache's
build grows its forest with) and :mod:`hexrun.kernels.recovery` (the recovery validity rule,
which the planner checks edges with), :mod:`hexrun.kernels.pairs` (the tracker's pair
monitor, each joint sample) and :mod:`hexrun.kernels.motion` (the motion estimate, each joint
sample). Their modules are plain Python and never import numba;
:func:`compiled` imports numba (the extra ``fast``) and compiles them in place, with numba's
on-disk cache (``cache=True``): next to the modules in ``__pycache__`` when that folder is
writable, else in numba's per-user cache (``~/.cache/numba``; ``NUMBA_CACHE_DIR`` overrides
both), so a robot compiles once. The numpy code stays the reference (docs/runtime.md,
"Two paths: numpy and compiled"). :func:`use_compiled` resolves the runtime key ``kernels``.
"""

from __future__ import annotations

import types

from hexrun.errors import ConfigError

KERNEL_CHOICES = ("auto", "numpy", "compiled")
"""Values of the runtime key ``kernels``."""
_JIT = {"cache": True, "error_model": "numpy", "nogil": True}
_compiled: list[types.ModuleType] = []  # the kernel modules once compiled in place


def compiled() -> tuple[types.ModuleType, types.ModuleType, types.ModuleType,
                        types.ModuleType]:
    """The modules :mod:`hexrun.kernels.stable`, :mod:`hexrun.kernels.recovery`,
    :mod:`hexrun.kernels.pairs` and :mod:`hexrun.kernels.motion` with their functions
    compiled by numba (lazily, on first call of each; from the disk cache when it holds
    them). Raises ImportError when numba is not installed or does not import."""
    from hexrun.kernels import motion, pairs, recovery, stable

    if not _compiled:
        import numba

        for module in (stable, recovery, pairs, motion):
            for name in module.KERNELS:
                setattr(module, name, numba.njit(**_JIT)(getattr(module, name)))
        _compiled.extend((stable, recovery, pairs, motion))
    return stable, recovery, pairs, motion


def numba_available() -> bool:
    """Whether numba imports (without compiling anything)."""
    try:
        import numba  # noqa: F401
    except ImportError:  # not installed, or an install that does not import
        return False
    return True


def use_compiled(kernels: str) -> bool:
    """The runtime key ``kernels``: "auto" (compiled when numba imports), "numpy" or
    "compiled" (ConfigError when numba does not import)."""
    if kernels not in KERNEL_CHOICES:
        raise ConfigError("runtime.kernels", kernels, f"one of {', '.join(KERNEL_CHOICES)}")
    if kernels == "numpy":
        return False
    available = numba_available()
    if kernels == "compiled" and not available:
        raise ConfigError("runtime.kernels", kernels,
                          "numba installed (pip install 'hexstab[fast]'), or 'auto'/'numpy'")
    return available
