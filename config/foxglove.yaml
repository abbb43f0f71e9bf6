# Seeing a run (package fuzzypi_viz): the scene that bag_record derives into a bag (parameter
# scene: true) and that foxglove_bridge serves live. Each is started with
#   --params-file config/robot.yaml --params-file config/sim.yaml --params-file config/foxglove.yaml
#   -p <node>:payload_mass:=<the run's payload>
# robot.yaml gives the model and frames, sim.yaml the payload's size and place (one source: the
# sim's own values); scripts/run_experiment.sh passes all of it (--view starts the bridge).
/**:
  ros__parameters:
    # Sim seconds between two points of the drawn end-effector paths (/viz/ee_path): 0.1 s is
    # 100 points over the 10 s reach, smooth for a minimum-jerk motion; each message holds the
    # whole path so far, so a viewer that seeks still sees all of it.
    path_period: 0.1
    # Most points a drawn path keeps (the oldest go): 100 s at 0.1 s, a long realtime run stays
    # a bounded message.
    path_points: 1000

foxglove_bridge:
  ros__parameters:
    # The Foxglove WebSocket server. Loopback: only this machine can connect. Another address
    # (an interface's, or 0.0.0.0) serves the run to that network, with no authentication.
    address: 127.0.0.1
    # Foxglove's default (foxglove_bridge's too); 0 = any free port, logged at start.
    port: 8765
    # Sim time: messages are logged at the last /clock and the server sends it as its time, so a
    # live view and a bag share one time axis (the layout's plots use it).
    use_sim_time: true
    # Subscribed and advertised from the start, before any client connects: the scene's inputs
    # and what config/foxglove_layout.json plots, so a live view has them from step 0 (and
    # foxglove-sdk's race of a channel made while a client is connected never hits them).
    topic_types:
      - /joint_states:sensor_msgs/msg/JointState
      - /torso/pose:geometry_msgs/msg/PoseStamped
      - /torso/angular_momentum:geometry_msgs/msg/Vector3Stamped
      - /ee/pose:geometry_msgs/msg/PoseStamped
      - /ee/target:geometry_msgs/msg/PointStamped
      - /fuzzy_pi/state:fuzzypi_msgs/msg/FuzzyPIState
    # Every other topic of the graph is found as it appears and forwarded, except these (the
    # scene's topics are derived here, never forwarded). Types not installed here are skipped.
    exclude_topics: ['/rosout', '/parameter_events']
    # Poll the graph for new topics this often [s].
    discovery_period: 0.5
    # Reader history per forwarded topic: a slow moment drops nothing unread.
    queue_depth: 100
    # Derive /tf, /tf_static, /robot_description and the markers from the live state.
    scene: true
