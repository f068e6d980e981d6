"""Synthetic inputs for the benchmarks and the tests, without the simulator (no MuJoCo).

``draw`` (where random choices come from: numpy or Hypothesis), ``slips`` (a stance tip
displaced along the ground, the joints re-solved), ``sensor_streams`` (bad tick sequences and
a long walk, checked against the runtime's spec), ``slope_streams`` (joints and IMU on tilted
ground, with an executor), ``artefact_fuzz`` (mutations of the golden artefact), ``robots``
(generated hexapods: a URDF and its TOML), ``walk_streams`` (the gait engine's joints and a
level IMU under a command schedule, optionally with a slip). Import the
modules themselves: this package exports nothing so that importing one pulls no other.
"""
