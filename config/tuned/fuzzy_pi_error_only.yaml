# fuzzy_pi_error_only: tuned by the study `default` (config/studies/default.yaml), trial 2 of 16,
# objective(s) 7.14747 on the training scenarios lift_fast_3kg, reach_slow_2kg.
# Knobs: {"ki_x": 0.32557223520115214, "ki_z": 0.547915003677777, "kp_x": 2.1737404028356457, "kp_z": 2.405936847465865, "spread": 1.1319648399084072, "universe_s_x": 0.08174082012622383, "universe_s_z": 0.16570823570858229}
# Use: fuzzy_pi_node --ros-args --params-file config/robot.yaml --params-file config/fuzzy_pi.yaml --params-file <this file>
fuzzy_pi_node:
  ros__parameters:
    mode: fuzzy_pi
    momentum_input: none
    kp: [2.1737404028356457, 1.0, 2.405936847465865]
    ki: [0.32557223520115214, 0.3, 0.547915003677777]
    rules_path: config/tuned/fuzzy_pi_error_only_rules.yaml
