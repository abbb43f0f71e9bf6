# Recorder and player of fuzzypi runs (package fuzzypi_bag). Used by scripts/record.sh and
# scripts/replay.sh:  --params-file config/bag.yaml
bag_record:
  ros__parameters:
    # The graph runs on sim time: stamp messages with the last /clock received, store nothing
    # before the first /clock, and record /clock itself.
    use_sim_time: true
    # output: set by scripts/record.sh (a folder that must not exist yet).
    # topics: not set = every topic discovered, including ones that appear later.
    # Subscribed at start, before their publishers exist, so the first lockstep steps of a
    # graph started together with the recorder are not lost to discovery: the topic contract.
    # /topic:pkg/msg/Type, or /topic:pkg/msg/Type:transient_local for a latched topic.
    topic_types:
      # The contract's /clock is reliable: recorded reliably too (a foreign, best-effort /clock
      # still drives the recorder's time if this entry is removed).
      - /clock:rosgraph_msgs/msg/Clock
      - /joint_states:sensor_msgs/msg/JointState
      - /imu/torso:sensor_msgs/msg/Imu
      - /torso/angular_momentum:geometry_msgs/msg/Vector3Stamped
      - /torso/pose:geometry_msgs/msg/PoseStamped
      - /ee/pose:geometry_msgs/msg/PoseStamped
      - /ee/target:geometry_msgs/msg/PointStamped
      - /fuzzy_pi/cmd_vel:geometry_msgs/msg/TwistStamped
      - /fuzzy_pi/state:fuzzypi_msgs/msg/FuzzyPIState
      - /arm_controller/commands:std_msgs/msg/Float64MultiArray
      # The simulator's ground truth of the torso, beside estimator_node's /torso/* in a run
      # on the estimated torso state (sim_node torso_state: estimator).
      - /truth/torso/pose:geometry_msgs/msg/PoseStamped
      - /truth/torso/angular_momentum:geometry_msgs/msg/Vector3Stamped
      # sim_node's balance read-out: the centre of pressure and the support polygon.
      - /support/cop:geometry_msgs/msg/PointStamped
      - /support/polygon:geometry_msgs/msg/PolygonStamped
      # Latched once per node at start (and after a parameter change): what it runs with, the
      # files it read included; replay_check recomputes a run from these.
      - /ik_node/effective_parameters:std_msgs/msg/String:transient_local
      - /fuzzy_pi_node/effective_parameters:std_msgs/msg/String:transient_local
      - /estimator_node/effective_parameters:std_msgs/msg/String:transient_local
    exclude_topics: ['/rosout', '/parameter_events']
    # 'none' or 'zstd' (storage-level chunk compression: readable by Foxglove and rosbag2).
    compression: none
    # Bytes of messages per MCAP chunk. rosbag2 uses 768 KiB; 256 KiB is about one second of
    # the full graph at 250 Hz, so a SIGKILL loses at most that (bag_recover keeps the rest).
    chunk_size: 262144
    # Close the open chunk at least this often [s] (bounds a SIGKILL's loss in time).
    flush_period: 1.0
    # Poll the graph for new topics this often [s].
    discovery_period: 0.5
    # Reader history per topic: deep, so a slow moment in Python overwrites nothing unread.
    queue_depth: 1000

bag_play:
  ros__parameters:
    # The player is the clock source when publish_clock is true: it runs on wall time.
    use_sim_time: false
    rate: 1.0
    start_offset: 0.0
    loop: false
    # true: publish /clock = bag time before each message (for sim-time nodes listening to the
    # replay) and do not replay a recorded /clock.
    publish_clock: false
    # Start once every publisher has this many subscriptions (and as many as the graph shows
    # for its topic) and no new one has come for discovery_settle [s], waiting at most
    # wait_timeout [s]: reliable DDS does not deliver to readers that match after a publish, and
    # a recorder of every topic (scripts/record.sh) subscribes only once it has discovered our
    # publishers (its discovery_period 0.5 s plus DDS discovery, whose periodic announcements
    # come every 3 s: 3 s covers both). discovery_settle 0 and wait_for_subscribers 0: at once.
    wait_for_subscribers: 0
    discovery_settle: 3.0
    wait_timeout: 10.0
    # Publisher history (at least): a reliable keep-last writer overwrites samples a slow
    # reader has not acknowledged yet; 1000 is 1 s of one 250 Hz topic replayed at rate 4, the
    # margin a recorder beside the player needs (it stores ~8,000 msg/s; a demo bag at rate 4
    # is ~12,000 msg/s).
    queue_depth: 1000
