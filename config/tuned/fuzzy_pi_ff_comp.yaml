# fuzzy_pi_ff_comp: tuned by the study `default` (config/studies/default.yaml), trial 14 of 16,
# objective(s) 3.61659 on the training scenarios lift_fast_3kg, reach_slow_2kg.
# Knobs: {"ki_x": 4.7185753735850895, "ki_z": 0.3320980026318629, "kp_x": 0.6091186706509071, "kp_z": 1.5657307918357384, "s_dot_filter": 0.2665159723110025, "spread": 1.2726699464777884, "universe_s_dot": 0.0004369814133514336, "universe_s_x": 0.0033548283647394273, "universe_s_z": 0.026466411643802035}
# Use: fuzzy_pi_node --ros-args --params-file config/robot.yaml --params-file config/fuzzy_pi.yaml --params-file <this file>
# and ik_node --ros-args --params-file config/robot.yaml --params-file config/ik.yaml --params-file <this file> (its ik_node section)
fuzzy_pi_node:
  ros__parameters:
    mode: fuzzy_pi
    feedforward: true
    kp: [0.6091186706509071, 1.0, 1.5657307918357384]
    ki: [4.7185753735850895, 0.3, 0.3320980026318629]
    rules_path: config/tuned/fuzzy_pi_ff_comp_rules.yaml
ik_node:
  ros__parameters: {torso_compensation: true}
