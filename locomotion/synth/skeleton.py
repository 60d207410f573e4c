"""The built-in character: a 22-joint human skeleton, metres, Y up, facing +Z, T-pose rest.

Proportions are those of a 1.75 m adult (hip joint at 0.93 m, shoulders 0.38 m apart, arm span
about the height). Every joint's rest frame is aligned with the world axes, so a joint's world
rotation reads directly as "how far this bone turned from the T-pose".
"""
import numpy as np

from ..model.skeleton import Skeleton

ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")

THIGH = 0.42          # hip joint -> knee
SHIN = 0.42           # knee -> ankle
ANKLE_HEIGHT = 0.09   # ankle above the ground with the foot flat
HIP_WIDTH = 0.09      # hip joint's sideways offset from the pelvis centre
HIP_DROP = 0.05       # hip joints below the Hips (root) joint
TOE_OFFSET = (0.0, -0.065, 0.13)   # ankle -> ball of the foot (LeftToeBase), foot frame
TOE_TIP = (0.0, 0.0, 0.06)         # ball -> toe tip (End Site), toe frame
# The heel's sole point in the foot's (ankle's) frame: where the heel meets the ground when flat.
HEEL = np.array([0.0, -ANKLE_HEIGHT, -0.055])

# (name, parent, offset); left = +X. Order is parent-before-child.
_JOINTS = [
    ("Hips", None, (0.0, 0.98, 0.0)),
    ("Spine", "Hips", (0.0, 0.09, -0.01)),
    ("Spine1", "Spine", (0.0, 0.12, 0.0)),
    ("Spine2", "Spine1", (0.0, 0.13, 0.01)),
    ("Neck", "Spine2", (0.0, 0.17, -0.01)),
    ("Head", "Neck", (0.0, 0.11, 0.02)),
    ("LeftShoulder", "Spine2", (0.035, 0.115, 0.0)),
    ("LeftArm", "LeftShoulder", (0.155, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", (0.29, 0.0, 0.0)),
    ("LeftHand", "LeftForeArm", (0.25, 0.0, 0.0)),
    ("RightShoulder", "Spine2", (-0.035, 0.115, 0.0)),
    ("RightArm", "RightShoulder", (-0.155, 0.0, 0.0)),
    ("RightForeArm", "RightArm", (-0.29, 0.0, 0.0)),
    ("RightHand", "RightForeArm", (-0.25, 0.0, 0.0)),
    ("LeftUpLeg", "Hips", (HIP_WIDTH, -HIP_DROP, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, -THIGH, 0.0)),
    ("LeftFoot", "LeftLeg", (0.0, -SHIN, 0.0)),
    ("LeftToeBase", "LeftFoot", TOE_OFFSET),
    ("RightUpLeg", "Hips", (-HIP_WIDTH, -HIP_DROP, 0.0)),
    ("RightLeg", "RightUpLeg", (0.0, -THIGH, 0.0)),
    ("RightFoot", "RightLeg", (0.0, -SHIN, 0.0)),
    ("RightToeBase", "RightFoot", TOE_OFFSET),
]
# End Sites: top of the head, finger tips, toe tips.
_SITES = [("Head", (0.0, 0.15, 0.0)), ("LeftHand", (0.18, 0.0, 0.0)),
          ("RightHand", (-0.18, 0.0, 0.0)), ("LeftToeBase", TOE_TIP), ("RightToeBase", TOE_TIP)]

NAMES = tuple(n for n, _, _ in _JOINTS)
J = {n: i for i, n in enumerate(NAMES)}


def build_skeleton():
    """The built-in Skeleton (metres)."""
    parents = [-1 if p is None else J[p] for _, p, _ in _JOINTS]
    offsets = np.array([o for _, _, o in _JOINTS], dtype=np.float64)
    channels = tuple(ROOT_CHANNELS if p is None else JOINT_CHANNELS for _, p, _ in _JOINTS)
    site_parents = np.array([J[p] for p, _ in _SITES], dtype=np.int32)
    site_offsets = np.array([o for _, o in _SITES], dtype=np.float64)
    return Skeleton(NAMES, np.array(parents, np.int32), offsets, channels, site_parents, site_offsets)
