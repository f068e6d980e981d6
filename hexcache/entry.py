"""The ``hexcache`` console script: the CLI, or one line naming the extra to install when the
workstation's packages (typer, scipy) are missing, as on a robot computer with hexrun alone."""

from __future__ import annotations

import sys

_EXTRA = {"typer": "cli", "click": "cli", "scipy": "cli", "rich": "cli"}


def main() -> None:
    """Run the ``hexcache`` command line."""
    try:
        from hexcache.cli import app
    except ModuleNotFoundError as exc:
        top = (exc.name or "").split(".")[0]
        if top not in _EXTRA:
            raise
        print(f"hexcache: the command line needs {top}, which is not installed: "
              f'pip install "hexstab[{_EXTRA[top]}]"', file=sys.stderr)
        raise SystemExit(1) from None
    app()


if __name__ == "__main__":  # python -m hexcache.entry, as the console script
    main()
