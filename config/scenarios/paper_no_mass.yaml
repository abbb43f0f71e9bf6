# The paper's run without payload (Section 5, Table 2 "without mass"): the 10 s reach-and-lift
# of config/trajectory.yaml, no realism. With the pi and fuzzy_pi controllers it gives
# results/table2.json's "no_mass" values to the last digit.
description: the paper's reach and lift, empty hand
duration: 10.0               # [s] the reach of Figs. 6-8
metric_window: [6.0, 10.0]   # [s] Table 2 averages |deviation| from 6 s on
seed: 0
trajectory:
  file: config/trajectory.yaml
payload:
  mass: 0.0
