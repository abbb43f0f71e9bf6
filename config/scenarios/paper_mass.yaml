# The paper's run with the 5 kg tool (Section 5, Table 2 "with mass"): the 10 s reach-and-lift
# of config/trajectory.yaml, the tool held from the start, no realism. With the pi and fuzzy_pi
# controllers it gives results/table2.json's "mass" values to the last digit.
description: the paper's reach and lift holding the 5 kg tool
duration: 10.0               # [s] the reach of Figs. 6-8
metric_window: [6.0, 10.0]   # [s] Table 2 averages |deviation| from 6 s on
seed: 0
trajectory:
  file: config/trajectory.yaml
payload:
  mass: 5.0                  # [kg] the paper's tool
