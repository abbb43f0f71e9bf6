# The short reference run that replay_check guards (tests/data/reference_run, re-recorded with
# `make reference`): the paper's Fuzzy-PI with the 5 kg tool, the first 2 s of the reach, only
# the topics replay_check reads, zstd-compressed so the committed bag stays well under 1 MB.
# The node parameters are the ones of config/ (recorded into the bag by each node).
duration: 2.0
metric_start: 1.0
conditions:
  mass: 5.0
controllers:
  fuzzy_pi: {mode: fuzzy_pi}
record_topics:
  - /clock
  - /joint_states
  - /torso/pose
  - /torso/angular_momentum
  - /ee/pose
  - /fuzzy_pi/cmd_vel
  - /fuzzy_pi/state
  - /arm_controller/commands
  - /ik_node/effective_parameters
  - /fuzzy_pi_node/effective_parameters
recorder:
  compression: zstd
