"""Inverse kinematics (wrappers over `locomotion.kernels.ik`).

- `ccd`: CCDChain (root or any pinned joint as base, joint limits), ccd() for one pose;
- `two_bone`: two_bone() corrections for legs in world space, LegIK per-frame job for L legs
  of N characters (applies the corrections, refreshes FK of the legs), Leg, legs_of,
  knee_axis, sole_flat_rotation;
- `ground`: lift_feet, pelvis_drop, rest_heights.
"""
from .ccd import CCDChain, CCDResult, JointLimits, ccd
from .ground import lift_feet, pelvis_drop, rest_heights
from .two_bone import Leg, LegIK, TwoBoneResult, knee_axis, legs_of, sole_flat_rotation, two_bone

__all__ = ["CCDChain", "CCDResult", "JointLimits", "ccd", "lift_feet", "pelvis_drop",
           "rest_heights", "Leg", "LegIK", "TwoBoneResult", "knee_axis", "legs_of",
           "sole_flat_rotation", "two_bone"]
