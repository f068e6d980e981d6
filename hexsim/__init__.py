"""hexsim: the robot's stand-in -- a kinematic gait engine and a MuJoCo body to run hexrun on.

Modules (one concept each):

- ``gait``: the tripod gait engine (pure numpy);
- ``mujoco_model`` (URDF -> MuJoCo model), ``sim`` (the running simulator), ``sensors``
  (35 Hz joints, 100 Hz IMU, the servo bus), ``slip_plate`` (the low-friction plate);
- ``executor`` (gait, path execution, hold, resume blend), ``pid_levelling`` (the peer
  baseline), ``scenario`` (world, trials, plate placement), ``runner`` (one closed-loop
  episode), ``metrics``, ``experiment`` (the protocol in parallel), ``report`` and
  ``figures`` (CSV, tables, figures), ``render`` (offscreen frame strips).

Importing hexsim must not import MuJoCo: only its simulator modules may.
"""

from hexsim.gait import MIN_SAMPLES as MIN_SAMPLES
from hexsim.gait import Cycle as Cycle
from hexsim.gait import TripodGait as TripodGait
from hexsim.gait import check_cycle_stable as check_cycle_stable

__version__ = "0.1.0"
