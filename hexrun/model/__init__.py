"""The robot model: the URDF (:mod:`hexrun.model.urdf`), forward kinematics
(:mod:`hexrun.model.kinematics`), the support plane (:mod:`hexrun.model.support`, the fast
path of the rule read plainly in :mod:`hexrun.model.support_reference`), the
constraint map f_C^T and M_constr (:mod:`hexrun.model.constraints`), and the robot assembled
from a config (:mod:`hexrun.model.robot`)."""
