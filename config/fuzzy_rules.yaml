# Rule base of the Fuzzy-PI gain scheduler (paper sections 3-4, eqs. 9-15, Table 1, Figs. 3-4).
# Read by fuzzypi_control.controllers (fuzzy_pi_node's parameter `rules_path` points here).
# The paper gives the rule matrix only; universes and output values were "designed by hands-on
# experiment" (Fig. 4), so each choice below is ours and carries its reason.

# Names of the five sets of every variable; the rule matrix and singleton lists use this order.
set_names: [NL, NS, ZO, PS, PL]

# t-norm of "s is A_j and s_dot is B_l" -> w_jl (eq. 12): min | product. The paper does not say;
# min is the textbook Mamdani/Sugeno "and".
conjunction: min

inputs:
  s:
    # Which signal is s (the Table 1 columns) for the X and Z engines:
    #   error           e = desired - measured [m]: the text's "an error of either X or Z position
    #                   of the end effector". Default: it makes the gains react to how far the arm
    #                   lags, which is what Table 1's monotone columns (NL..PL) encode.
    #   error_change    e(t) - e(t-1) [m per control step].
    #   position_change x_e(t) - x_e(t-1) [m per control step]: eq. (14) read literally.
    signal: error
    # Universe [lo, hi] (five evenly spaced sets; or {peaks: [5 increasing values]}).
    # Sized from in-process PyBullet runs of the PI (config/trajectory.yaml, 0 and 5 kg): the
    # largest |e_x| was 0.018 m and |e_z| 0.065 m. X +-0.02 m and Z +-0.06 m put those lags at
    # the edge sets (PL = Table 1's "arm far behind"), so the gains are scheduled over the
    # whole run; wider universes kept the rules in the ZO-output region and the gains at ZO.
    universe:
      x: [-0.02, 0.02]
      z: [-0.06, 0.06]
  s_dot:
    # Which signal is s_dot (the Table 1 rows), from the torso angular momentum about world Y:
    #   momentum_change H_y(t) - H_y(t-1) [N*m*s per control step]: eq. (15). Default.
    #   momentum_rate   (H_y(t) - H_y(t-1)) / dt [N*m]: the same, independent of the period.
    #   momentum        H_y(t) [N*m*s].
    #   none            held at 0 (ZO): an ablation, the gains scheduled by the error alone
    #                   (`batch_run --momentum-input none`).
    signal: momentum_change
    # First-order low-pass on s_dot [s], 0 = none (the paper). In the in-process PyBullet loop
    # the raw per-step change and the gains it schedules lock into a 2-step limit cycle (Kp_z
    # 1.2 <-> 1.8, dH_y +-0.006 N*m*s every 4 ms) during the lift; 0.05 s still let it through
    # (~14 % of steps), 0.2 s removed it (< 0.2 %) and still follows the ~1-4 s momentum swings
    # of the reach.
    filter_time_constant: 0.2
    # +-0.0005 N*m*s per 4 ms step (+-0.125 N*m): in those PI runs |dH_y| per step had a median
    # of ~1e-4 and a 99th percentile of ~1e-3, so the reach's swings span NS/PS to the edge sets.
    universe: [-0.0005, 0.0005]

# Table 1 as printed: rows = s_dot set (NL..PL), columns = s set (NL..PL); entries = output set.
rules:
  - [NL, NL, NS, PS, PL]  # s_dot NL
  - [NL, NS, ZO, ZO, PL]  # s_dot NS
  - [NL, ZO, ZO, ZO, PL]  # s_dot ZO
  - [NL, ZO, ZO, PS, PL]  # s_dot PS
  - [NL, NS, PS, PL, PL]  # s_dot PL

# Singleton value of each output set (NL, NS, ZO, PS, PL) per gain; COA over them, eq. (12).
# ZO = the paper's fixed gains (Kp_x 1.0, Ki_x 1.0, Kp_z 1.0, Ki_z 0.5), so with s_dot = 0 and
# |s| within the NS..PS peaks (all firing rules give ZO) the Fuzzy-PI is exactly the PI.
# Edges at 0.5x and 2x the fixed gain: a pure velocity-commanded integrator stays stable for any
# positive gains, and a 4x span is wide enough to be seen in Figs. 9-10 yet keeps the 4 ms loop's
# Kp * dt far below 1. Monotone NL < ... < PL: Table 1's PL column (arm lagging) raises the gains.
outputs:
  kp_x: [0.5, 0.75, 1.0, 1.5, 2.0]
  ki_x: [0.5, 0.75, 1.0, 1.5, 2.0]
  kp_z: [0.5, 0.75, 1.0, 1.5, 2.0]
  ki_z: [0.25, 0.375, 0.5, 0.75, 1.0]
