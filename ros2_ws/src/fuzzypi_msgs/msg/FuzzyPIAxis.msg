# One Cartesian axis of the Fuzzy-PI controller in one control step.
# Units: metres, seconds, N*m*s (momentum), rad/s never appears here.

string name                   # "x", "y" or "z" (world frame, REP-103)

float64 desired               # desired end-effector position [m]
float64 measured              # measured end-effector position [m]
float64 error                 # e = desired - measured [m], eq. (8)
float64 error_integral        # integral of e over sim time [m*s], eq. (8)
float64 error_change          # e(t) - e(t-1) [m], eq. (14), fuzzy input s
float64 momentum_change       # torso momentum change about Y [N*m*s], eq. (15), fuzzy input s-dot

# Fuzzification: membership of each input in NL, NS, ZO, PS, PL (order of set_names).
float64[5] error_membership
float64[5] momentum_membership
# Firing strength w_jl of rule (j = error set, l = momentum set), row-major 5x5, eq. (12).
float64[25] rule_strength

bool adaptive                 # true: gains come from the fuzzy engine; false: fixed gains
float64 kp                    # proportional gain in force this step [1/s]
float64 ki                    # integral gain in force this step [1/s^2]

float64 feedforward           # desired-velocity feed-forward [m/s] (0 when disabled)
float64 command               # Cartesian velocity command of this axis [m/s], after limits
bool saturated                # true when the speed limit clipped the command
