"""hexcache: the workstation tool of hexstab (record gait cycles, build and inspect the cache)."""

__version__ = "0.1.0"
