# fuzzy_pi_node: the PI / Fuzzy-PI end-effector controller (paper sections 3-5).
# Started with --params-file config/robot.yaml --params-file config/fuzzy_pi.yaml; the in-process
# batch runner reads this same file (fuzzypi_control.controllers.config_from_parameters).
fuzzy_pi_node:
  ros__parameters:
    # Every stamp is sim time; dt comes from the step stamps, never from a clock.
    use_sim_time: true
    # fuzzy_pi: X and Z gains scheduled by fuzzy inference, eqs. (9)-(13); pi: fixed gains, eq. (8).
    mode: fuzzy_pi
    # Rule base, universes, singletons and input signals (a path parameter, as urdf_path).
    rules_path: config/fuzzy_rules.yaml
    # Waypoints of the 10 s reach (offsets from the first measured end-effector position).
    trajectory_path: config/trajectory.yaml
    # Fixed gains [x, y, z] of section 5 ("trial and error with the robot holding a tool"):
    # the PI's gains, Y's gains in both modes, and the ZO singletons of the fuzzy outputs.
    kp: [1.0, 1.0, 1.0]   # [1/s]
    ki: [1.0, 0.3, 0.5]   # [1/s^2]
    # clamping | back_calculation | none. The paper names none; clamping (conditional
    # integration) only acts while the speed limit clips, so an unsaturated run is the paper's PI.
    anti_windup: clamping
    # back_calculation only: tracking gain [1/s] of the integral towards the saturated command.
    back_calculation_gain: 1.0
    # |integral| bound per axis [m*s]; 0 = none (the paper's PI has none).
    integral_limit: 0.0
    # Cartesian end-effector speed limit [m/s], direction kept; 0 = none. The reach peaks at
    # ~0.12 m/s, so 0.5 m/s only clips after a large disturbance (a safe speed for a humanoid's arm
    # next to people; the IK adds its own joint-speed limits).
    speed_limit: 0.5
    # Add the desired velocity to the command. false = the paper's controller.
    feedforward: false
    # The s-dot input's signal when not '' (then config/fuzzy_rules.yaml's inputs.s_dot.signal).
    # `none` holds it at ZO: the ablation run of config/experiment.yaml (error-only scheduling).
    momentum_input: ''
    # Inputs of different stamps waiting for their partner; older ones are dropped and counted.
    max_pending: 20
