# Interaction torque between the user and the exoskeleton (WECC spec §3.4), as generalized forces of the
# stance model: the torque the USER applies to the EXOSKELETON (+ tau*qdot > 0 means the human does work on the exo).
# Used for the estimate (topic interaction_torque) and for the desired value of the haptic renderer
# (topic interaction_torque_desired); the simulator's ground truth uses the same layout.
std_msgs/Header header

# Component order, fixed: [backpack pitch (moment about the stance ankle), left hip, left knee, right hip, right knee]
uint8 BACKPACK=0
uint8 LEFT_HIP=1
uint8 LEFT_KNEE=2
uint8 RIGHT_HIP=3
uint8 RIGHT_KNEE=4
float64[5] torque       # [Nm]; hip flexion positive, knee flexion negative

uint8 gait_state        # GaitState.state the value was computed in
bool valid              # false when the inputs were bad or stale (then torque is all zeros and must not be used)
