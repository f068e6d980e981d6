"""The kinematic gait engine (pure numpy, no simulator: ``hexcache record-cycle`` and the
cache build use it): the tripod gait and the swing and blend profiles."""

from hexgait.profiles import bump as bump
from hexgait.profiles import min_jerk as min_jerk
from hexgait.tripod import TripodGait as TripodGait
