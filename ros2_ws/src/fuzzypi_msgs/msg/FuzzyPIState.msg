# State of the Fuzzy-PI end-effector controller, published once per control step.

uint8 MODE_PI = 0             # fixed-gain PI, eq. (8): the baseline
uint8 MODE_FUZZY_PI = 1       # gains scheduled by fuzzy inference, eqs. (9)-(13)
uint8 STATUS_ACTIVE = 0       # following the reference trajectory
uint8 STATUS_HOLDING = 1      # disabled (~/enable false): holding the end-effector, integrals frozen

std_msgs/Header header        # stamp = the control step's sim time, frame_id = world frame
uint8 mode
uint8 status                  # STATUS_*
string[5] set_names           # names of the fuzzy sets, e.g. NL NS ZO PS PL
FuzzyPIAxis[3] axes           # x, y, z in that order
float64 trajectory_time       # time since the reference trajectory started [s]
uint32 rejected_inputs        # inputs rejected so far (NaN, unpaired, out of order)
