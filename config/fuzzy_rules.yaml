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
    # X: +-0.05 m, about the PI's average X deviation in Table 2 (0.035-0.047 m), so a lag of that
    # size already schedules the edge sets.
    # Z: +-0.15 m: Table 2's Z deviations are ~0.10-0.13 m; wider so Z is not pinned at PL.
    universe:
      x: [-0.05, 0.05]
      z: [-0.15, 0.15]
  s_dot:
    # Which signal is s_dot (the Table 1 rows), from the torso angular momentum about world Y:
    #   momentum_change H_y(t) - H_y(t-1) [N*m*s per control step]: eq. (15). Default.
    #   momentum_rate   (H_y(t) - H_y(t-1)) / dt [N*m]: the same, independent of the period.
    #   momentum        H_y(t) [N*m*s].
    signal: momentum_change
    # +-0.002 N*m*s per 4 ms step (= +-0.5 N*m): a 10 kg arm whose CoM (~0.4 m out) accelerates
    # at ~0.1 m/s^2 in the lift phase changes the momentum by ~0.4 N*m; sized so that phase
    # reaches the edge sets. Re-tune from a recorded run if the simulator's torso is stiffer.
    universe: [-0.002, 0.002]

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
