"""The cache build: the gait cycle's file, the forest grown around it, the artefact written
(:mod:`.writer`), and an artefact's summary and verification (:mod:`.inspect`)."""

from hexcache.build.cache import BuildReport as BuildReport
from hexcache.build.cache import build_cache as build_cache
from hexcache.build.cache import seed_indices as seed_indices
from hexcache.build.interrupt import Interrupt as Interrupt
from hexcache.build.interrupt import interrupt_on_signals as interrupt_on_signals
