"""The ``hexcache`` command line: thin commands over library functions, one module each. Each
command parses its arguments, loads the config, calls one library function and prints one
result line; project errors become one line on stderr and exit code 1
(:func:`~hexcache.cli.base.reported`), usage mistakes one line and exit code 2
(:mod:`hexcache.cli.usage`). Add a command by writing a module whose function runs under
``with reported():`` and registering it below with ``cls=Command``."""

from hexcache.cli import build, experiment, inspect, record_cycle, replay
from hexcache.cli.base import app as app
from hexcache.cli.usage import Command

app.command("record-cycle", cls=Command)(record_cycle.record_cycle)
app.command("build", cls=Command)(build.build)
app.command("inspect", cls=Command)(inspect.inspect)
app.command("replay", cls=Command)(replay.replay)
app.command("experiment", cls=Command)(experiment.experiment)
