"""Joint names, order and conventions used everywhere in exo-stack (WECC spec §1.4, DESIGN.md).

Sagittal frame: x forward, y up, z to the subject's right; angles counter-clockwise positive seen from the right.
Hip flexion is positive, knee flexion is negative; the backpack pitch theta0 is 0 upright, positive leaning back.
"""

JOINT_NAMES: tuple[str, ...] = ("left_hip", "left_knee", "right_hip", "right_knee")
JOINT_INDEX: dict[str, int] = {n: i for i, n in enumerate(JOINT_NAMES)}
#: order of the 5-vectors (stance-model coordinates): backpack pitch, then the joints.
COORD_NAMES: tuple[str, ...] = ("backpack_pitch",) + JOINT_NAMES
HIPS: tuple[int, int] = (0, 2)
KNEES: tuple[int, int] = (1, 3)
LEGS: tuple[str, str] = ("left", "right")
#: stimulation channels (hybrid FES spec §1): quadriceps extend the knee, hamstrings flex it.
STIM_CHANNELS: tuple[str, ...] = ("left_quadriceps", "left_hamstrings", "right_quadriceps", "right_hamstrings")
#: antagonist pairs that must never be stimulated together.
ANTAGONISTS: tuple[tuple[str, str], ...] = (
    ("left_quadriceps", "left_hamstrings"),
    ("right_quadriceps", "right_hamstrings"),
)
