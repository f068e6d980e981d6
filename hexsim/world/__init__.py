"""The simulated world (MuJoCo): the robot's URDF compiled into a model, the running simulator,
the servo bus and sensor streams, and the terrain (low-friction plates, a hole, a slope)."""

from hexsim.world.config import SimConfig as SimConfig
from hexsim.world.model import build_sim as build_sim
from hexsim.world.model import build_spec as build_spec
from hexsim.world.sensors import ImuSample as ImuSample
from hexsim.world.sensors import JointSample as JointSample
from hexsim.world.sensors import Sample as Sample
from hexsim.world.sensors import SensorConfig as SensorConfig
from hexsim.world.sensors import SensorStreams as SensorStreams
from hexsim.world.sim import FLOOR_GEOM as FLOOR_GEOM
from hexsim.world.sim import FootContacts as FootContacts
from hexsim.world.sim import ImuReading as ImuReading
from hexsim.world.sim import Sim as Sim
from hexsim.world.terrain import PLATE_GEOM as PLATE_GEOM
from hexsim.world.terrain import Hole as Hole
from hexsim.world.terrain import PlateConfig as PlateConfig
from hexsim.world.terrain import Terrain as Terrain
