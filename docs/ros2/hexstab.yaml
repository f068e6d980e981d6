# Parameters of hexstab-node (docs/ros2.md): `hexstab-node --ros-args --params-file hexstab.yaml`.
# The node is named hexstab (`/**:` would match any name). Paths are relative to where it starts.
hexstab:
  ros__parameters:
    artefact: artifacts/phantomx_tripod.h5   # hexcache build ... --out this file
    config: configs/phantomx_tripod.toml     # its [runtime] table gives the runtime.* defaults
    joint_topic: /joint_states
    imu_topic: /imu/data
    imu_frame: flu                           # or frd for an NED/FRD AHRS
    event_log: ""                            # "": none; else a JSON-lines file
    runtime:                                 # any [runtime] key (docs/config.md), over the TOML's
      plan_budget_s: 0.05
