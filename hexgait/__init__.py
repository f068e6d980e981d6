"""The kinematic gait engine (pure numpy, no simulator: ``hexcache record-cycle`` and the
cache build use it): the recorded tripod cycle, the swing and blend profiles, and the
gait engine that walks tripod, ripple and wave gaits under a body-velocity command."""

from hexgait.command import Envelope as Envelope
from hexgait.command import Twist as Twist
from hexgait.engine import GaitEngine as GaitEngine
from hexgait.engine import WalkState as WalkState
from hexgait.gaits import GaitPattern as GaitPattern
from hexgait.gaits import gait_pattern as gait_pattern
from hexgait.profiles import bump as bump
from hexgait.profiles import min_jerk as min_jerk
from hexgait.tripod import TripodGait as TripodGait
