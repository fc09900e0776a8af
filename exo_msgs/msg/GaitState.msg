# Gait state of the exoskeleton (WECC spec §2, Fig. 2), published on every foot-force update.
# Frames and signs follow exo-stack's sagittal convention: x forward, y up, z to the subject's right;
# angles counter-clockwise positive seen from the right.
std_msgs/Header header

uint8 FLIGHT=0          # no foot in contact (treated as a fault by the controllers)
uint8 LEFT_STANCE=1     # only the left foot in contact
uint8 RIGHT_STANCE=2    # only the right foot in contact
uint8 DOUBLE_STANCE=3   # both feet in contact
uint8 state

bool left_stance        # left leg phase: stance when its foot is in contact (LEFT_STANCE or DOUBLE_STANCE)
bool right_stance       # right leg phase
float64 alpha           # (8) share of the vertical load on the left foot, in [0, 1]; 1 in LEFT_STANCE, 0 in RIGHT_STANCE
float64 gamma           # (18) horizontal/vertical GRF ratio of the feet in double stance (dimensionless), 0 otherwise
float64 left_force      # vertical force on the left foot used for the decision [N]
float64 right_force     # vertical force on the right foot [N]
float64 time_in_state   # time since the last state change [s]
