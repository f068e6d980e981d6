"""hexsim: the robot's stand-in (a kinematic gait engine; the simulated body comes later).

Importing hexsim must not import MuJoCo: only its simulator modules may.
"""

from hexsim.gait import MIN_SAMPLES as MIN_SAMPLES
from hexsim.gait import Cycle as Cycle
from hexsim.gait import TripodGait as TripodGait
from hexsim.gait import check_cycle_stable as check_cycle_stable

__version__ = "0.1.0"
