# Simulator ground truth (topic sim/ground_truth): for evaluation only, never for controllers.
# Order of 5-vectors: [backpack pitch, left hip, left knee, right hip, right knee]; of 4-vectors the joints.
# Frame: treadmill belt frame, x forward, y up (sagittal), z to the subject's right.
std_msgs/Header header

float64[5] interaction_torque   # [Nm] true interaction torque as generalized forces of the stance model (WECC §9.2)
float64[5] human_torque         # [Nm] torque the human model applies (equals interaction_torque for the torque-source human)
float64[4] motor_torque         # [Nm] link-side torque the drives actually applied (after limits and delay)
float64[4] friction_torque      # [Nm] link-side friction torque acting on the joints
float64[2] muscle_torque        # [Nm] FES muscle torque at [left knee, right knee] (knee flexion negative)
float64[2] grf_left             # [N] ground reaction force on the left ankle [x, y]
float64[2] grf_right            # [N] ground reaction force on the right ankle [x, y]
bool left_contact
bool right_contact
float64 alpha                   # true vertical load share of the left foot (8)
float64[7] q                    # [m, m, rad, rad x4] flight-model coordinates [x0, y0, theta0, LH, LK, RH, RK]
float64[7] v                    # velocities of q
float64 gait_phase              # [0, 1) phase of the reference gait (left heel strike = 0)
uint8 EVENT_NONE=0
uint8 EVENT_LEFT_HEEL_STRIKE=1
uint8 EVENT_LEFT_TOE_OFF=2
uint8 EVENT_RIGHT_HEEL_STRIKE=4
uint8 EVENT_RIGHT_TOE_OFF=8
uint8 events                    # bit mask of the gait events detected in this sample
bool fallen                     # the plant left the valid walking region (trial failed)
