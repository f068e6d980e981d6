"""What a gait generator should do, from the stabiliser's decisions: the ``~/gait_command``
line the ROS 2 node publishes (std_msgs/String) whenever it changes.

Three commands, each a line of space-separated fields, the command first:
``walk t=T`` (walk on from your own phase), ``hold t=T`` (hold the pose: a recovery or a
fault) and ``resume t=T phase=P gait=G`` (walk again from phase ``P`` in [0, 1) of gait
``G``). ``T`` is the decision's time on the sensors' clock [s], ``P`` exact (``repr``).
docs/ros2.md.
"""

from __future__ import annotations

from typing import Any

WALK, HOLD, RESUME = "walk", "hold", "resume"


class GaitCommands:
    """Decisions in, a command line out when the gait must change what it does.

    Args:
        gait: the gait's name, passed on with ``resume``.
    """

    def __init__(self, gait: str) -> None:
        self.gait = gait
        self.state: str | None = None  # walk or hold, as last commanded

    def __call__(self, decision: Any) -> str | None:
        """The line for ``decision``, or None when the gait goes on as commanded."""
        kind, t = str(decision.kind), float(decision.t)
        if kind == RESUME and decision.phase is not None:
            self.state = WALK
            return f"{RESUME} t={t:.9f} phase={float(decision.phase)!r} gait={self.gait}"
        want = WALK if kind == "continue" else HOLD
        if want == self.state:
            return None
        self.state = want
        return f"{want} t={t:.9f}"


def parse_gait_command(line: str) -> tuple[str, dict[str, str]]:
    """A command line as (command, field -> value): what a gait node in Python would do."""
    command, *fields = line.split()
    return command, dict(f.split("=", 1) for f in fields)
