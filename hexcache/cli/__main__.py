"""``python -m hexcache.cli``: the ``hexcache`` command."""

from hexcache.cli import app

app()
