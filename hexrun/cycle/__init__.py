"""The gait cycle the cache is built around: the sampled cycle (:mod:`hexrun.cycle.cycle`), its
pace (:mod:`hexrun.cycle.pace`) and the search for the cycle sample nearest a configuration
(:mod:`hexrun.cycle.search`)."""

from hexrun.cycle.cycle import MIN_SAMPLES as MIN_SAMPLES
from hexrun.cycle.cycle import Cycle as Cycle
from hexrun.cycle.cycle import check_cycle_stable as check_cycle_stable
from hexrun.cycle.pace import cycle_sample_dt as cycle_sample_dt
from hexrun.cycle.search import CycleSearch as CycleSearch
