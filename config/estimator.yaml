# estimator_node: /torso/pose and /torso/angular_momentum from /joint_states and /imu/torso, what
# a real humanoid driver publishes (fuzzypi_control/estimator.py has the method).
# Started as: scripts/run_node.sh fuzzypi_control estimator_node --ros-args
#   --params-file config/robot.yaml --params-file config/estimator.yaml
#   [-p estimator_node:payload_mass:=5.0]
# The robot (urdf_path, world_frame, base_link = the torso, ee_link) comes from robot.yaml. Every
# parameter is read at start: the feet are anchored at the first state.
estimator_node:
  ros__parameters:
    # Stamps come from the messages; dt is never needed (velocities are measured, not differenced).
    use_sim_time: true
    # The IMU reports this link's frame: orientation in world, angular velocity in its axes.
    imu_link: torso
    # The stance feet, anchored where they stand at the first state: both (the robot stands on
    # its two feet throughout the reach), or one ([r_foot]) for a single stance.
    feet: [l_foot, r_foot]
    # The point of each foot that stays on the ground, in its link frame [m]: the centre of the
    # sole, the bottom face of the foot's collision box in urdf/thor_rd.urdf (box centre
    # 0.03 0 -0.055, 0.05 m high).
    sole_point: [0.03, 0.0, -0.08]
    # The ground the soles stand on: world z [m] (sim_node's ground plane is z = 0).
    ground_height: 0.0
    # World x, y of the soles' midpoint at the first state [m], which fixes the world frame the
    # pose is given in. sim_node stands the robot with its pelvis above the world origin in the
    # initial posture: the ankles right below the hips, the soles' centres 0.03 m ahead of the
    # ankles, so (0.03, 0); the feet do not move while it settles (< 0.02 mm, measured). On a
    # real robot: where the odometry frame is to start (e.g. 0, 0).
    anchor_xy: [0.03, 0.0]
    # Noise of each source of the base velocity, as a standard deviation per control period;
    # the estimate weighs every equation by 1 / std (weighted least squares).
    # Gyro: a typical MEMS IMU, Bosch BMI088 (datasheet BST-BMI088-DS001: gyro noise density
    # 0.014 deg/s/sqrt(Hz)), averaged over one 4 ms control period, i.e. a bandwidth of
    # f_s / 2 = 125 Hz: 0.014 * sqrt(125) = 0.157 deg/s = 2.7e-3 rad/s. The accuracy test gives
    # sim_node this same noise (its gyro_noise) for the noisy case.
    gyro_noise: 2.7e-3          # rad/s
    # A stance foot's sole is taken as still; how far from still it may be (std), the sole
    # point's velocity and the foot's angular velocity about its own x (roll), y (pitch), z.
    # With both feet flat the legs alone fix the whole base velocity, and these weights let
    # them outvote the gyro's noise, whose ~11 N m s per rad/s gain to the momentum (the upper
    # body ~1 m above the ankles) is otherwise a third of the slow reach's momentum range
    # (measured, gyro alone: 33 % on Y without the tool). But a foot is not quite still:
    # sim_node's soles slide by < 1e-5 m/s and its feet rock, most about their long axis (a
    # sole 0.12 m wide and 0.24 m long rolls more easily than it pitches): 1.5-1.7e-4 rad/s rms
    # in roll and 2-3e-5 in pitch during the paper's reach, 4.5e-4 in roll and 1.2e-4 in pitch
    # during the training library's lateral sweep (measured). Roll is therefore weighed like
    # the gyro (2.7e-3), pitch and yaw at 1e-3: the lateral sweep's X momentum error is 3.6 % of
    # its range with clean sensors (5.3 % with 1e-3 in roll) and 11.7 % with the MEMS gyro
    # noise (20.6 % with 5e-3 in roll).
    foot_linear_noise: 1.0e-3                      # m/s
    foot_angular_noise: [2.7e-3, 1.0e-3, 1.0e-3]   # rad/s, about the foot's x, y, z
    # Huber threshold of that fit [std]: an equation further off than this (a foot that tilts
    # or slips under a push) is down-weighted to threshold / residual, 0 = plain least squares.
    # With clean sensors and flat feet every residual stays below it (the fit is unchanged,
    # measured on the paper's reach); in the training library's lateral push the Y momentum
    # error falls from 9.8 % to 6.1 % of its range, in the push during the reach from 5.1 % to
    # 4.6 % (measured; 2 or 1 do no better).
    outlier_threshold: 3.0
    # The tool held by ee_link, a solid sphere, as sim_node attaches it (config/sim.yaml
    # payload_offset, payload_radius; the experiment passes payload_mass per condition).
    payload_mass: 0.0                   # kg
    payload_offset: [0.0, 0.0, -0.05]   # m, in the ee_link frame
    payload_radius: 0.05                # m
    # Inputs of one topic kept while their partner of the same stamp is awaited.
    max_pending: 20
    # /joint_states and /imu/torso are subscribed once /torso/pose and /torso/angular_momentum
    # each have this many matched subscribers, so a lockstep driver (which waits for a
    # subscriber on /imu/torso) starts only when the first estimate has somewhere to go.
    # run_experiment.sh asks 2: the controller side and the recorder.
    min_subscribers: 1
