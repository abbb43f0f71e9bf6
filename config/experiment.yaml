# The paper's experiment (Section 5): two conditions x two controllers, one 10 s reach each.
# Read by scripts/run_experiment.sh (graph runs) and fuzzypi_experiments.batch (in-process runs);
# node parameters themselves stay in the node files (robot.yaml, sim.yaml, ik.yaml, fuzzy_pi.yaml).

duration: 10.0        # s of sim time: the reach of Figs. 6-8
metric_start: 6.0     # Table 2 averages |deviation| from 6 s into the motion on
# Graph runs at once (run_experiment --jobs overrides it), at most one per CPU; each its own
# processes, DDS domain, bag and logs. Lockstep runs: the numbers are the same for any value.
jobs: 2

# Condition name -> sim_node payload_mass [kg]. The paper's tool is 5.0 kg (Section 5).
conditions:
  no_mass: 0.0
  mass: 5.0

# Controller name -> fuzzy_pi_node parameters of that run. pi and fuzzy_pi are the paper's;
# fuzzy_pi_error_only goes past it: the Fuzzy-PI with its torso-momentum input held at ZO, so the
# gains follow the end-effector error alone. Its difference to fuzzy_pi is what listening to the
# body's balance adds.
controllers:
  pi: {mode: pi}
  fuzzy_pi: {mode: fuzzy_pi}
  fuzzy_pi_error_only: {mode: fuzzy_pi, momentum_input: none}

# Beyond the paper: the runs of these controllers again, both conditions, on the estimated torso
# state, as on a real robot: sim_node publishes only what a real humanoid driver does
# (torso_state: estimator; /joint_states, /imu/torso, /clock) and estimator_node
# (config/estimator.yaml) makes /torso/pose and /torso/angular_momentum from them. Run in
# process by the analysis (estimator_node's core in the loop: a graph run's numbers, no bag) or,
# with run_experiment.sh --estimated-as-graph, recorded to bags/<condition>_<controller>_estimated/
# with the sim's ground truth beside the estimate; the report gives Table 2 on the estimate beside
# Table 2 on the truth. [] (or run_experiment.sh --no-estimator) runs none.
estimator:
  controllers: [pi, fuzzy_pi]
  record_topics:                          # recorded in these runs besides record_topics
    - /truth/torso/pose
    - /truth/torso/angular_momentum
    - /estimator_node/effective_parameters  # latched: what the estimator ran with

# Beyond the paper, the fair baseline: the PI and the Fuzzy-PI tuned with the same budget by the
# default study (make study, config/studies/default.yaml, docs/studies.md), read from their
# committed parameter files (so the demo does not rerun the study) and run in both conditions as
# the paper's controllers are (fuzzy_pi_node --params-file <file> after fuzzy_pi.yaml): by
# default in process by the analysis (fuzzypi_experiments.batch, the numbers of a graph run, no
# bag), with run_experiment.sh --tuned-as-graph as graph runs to bags/<condition>_<name>/. The
# report sets them beside the paper's PI and Fuzzy-PI. {} (or run_experiment.sh --no-tuned) runs
# none.
tuned:
  tuned_pi: config/tuned/pi.yaml
  tuned_fuzzy_pi: config/tuned/fuzzy_pi.yaml

# Beyond the paper: the IK cancels the torso's motion at the hand (ik_node torso_compensation,
# config/ik.yaml). The PI and the Fuzzy-PI with velocity feed-forward and the compensation, tuned
# by the default study with the same budget as the others, from their committed files (each with
# an ik_node section: the file goes to ik_node too), both conditions, made as the tuned: runs
# are (in process; --tuned-as-graph: to bags/<condition>_<name>/); the report's section
# "Beyond the paper: the torso's motion cancelled at the hand" sets them beside the paper's and
# the tuned controllers. {} (or run_experiment.sh --no-tuned) runs none.
compensated:
  tuned_pi_ff_comp: config/tuned/pi_ff_comp.yaml
  tuned_fuzzy_pi_ff_comp: config/tuned/fuzzy_pi_ff_comp.yaml

# Table 2 of the paper [m], shown beside ours in results/.
paper_table2:
  no_mass: {pi: {x: 0.04701, y: 0.01897, z: 0.12726}, fuzzy_pi: {x: 0.03549, y: 0.01567, z: 0.11043}}
  mass: {pi: {x: 0.03502, y: 0.01277, z: 0.12889}, fuzzy_pi: {x: 0.02053, y: 0.00496, z: 0.10050}}

# Topics each run records to bags/<condition>_<controller>/.
record_topics:
  - /clock
  - /joint_states
  - /imu/torso
  - /torso/angular_momentum
  - /torso/pose
  - /torso/twist                         # read by an IK with torso_compensation (replay_check)
  - /ee/pose
  - /ee/target
  - /fuzzy_pi/cmd_vel
  - /fuzzy_pi/state
  - /arm_controller/commands
  - /ik_node/effective_parameters        # latched: what each controller node ran with,
  - /fuzzy_pi_node/effective_parameters  # read by replay_check

# bag_record parameters of every run (-p bag_record:<key>:=<value>).
recorder:
  # Also write what Foxglove draws into each bag, derived by the recorder from the recorded
  # state (fuzzypi_viz: /tf and /tf_static of every link, /robot_description, /viz/markers of the
  # desired and measured end-effector and the payload, /viz/ee_path, /viz/torso_pitch); nothing
  # more is published over DDS. Open a bag with config/foxglove_layout.json (docs/foxglove.md).
  scene: true
