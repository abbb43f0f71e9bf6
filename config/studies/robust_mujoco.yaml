# The robust study on MuJoCo: the same families, replicates, budget, sampler seeds, training and
# test scenarios, noise seeds and comparisons as config/studies/robust.yaml, every run on the
# MuJoCo plant (4-4.5x quicker per simulated second than PyBullet's, so the study fits one
# sitting of two cores: 68 min here, docs/studies.md). Results in results/study/robust_mujoco/.
extends: config/studies/robust.yaml
name: robust_mujoco
description: >
  The robust study on the MuJoCo plant: the paper's six controller families tuned four times
  each, independently, with 64 trials on six training scenarios, then judged with the paper's
  untuned PI and Fuzzy-PI on ten held-out scenarios, three noise seeds each, at budgets of 8 to
  64 trials, with the same realism; only the physics engine differs from the robust study.
engine: mujoco   # every run, train and test (sim_node's engine, config/sim.yaml)
