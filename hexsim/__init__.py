"""hexsim: the robot's stand-in -- a MuJoCo world to run hexrun in, walked by :mod:`hexgait`.

Sub-packages, dependencies pointing down the list: ``world`` (URDF -> MuJoCo model,
simulator, servo bus and sensors, terrain), ``control`` (executor, controller under test, PID
baseline), ``experiment`` (scenario, run, analysis, report), ``io`` (bags).
Importing hexsim does not import MuJoCo.
"""

__version__ = "0.1.0"
