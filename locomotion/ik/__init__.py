"""Inverse kinematics: CCD chains, two-bone legs, ground helpers (wrappers over kernels/ik)."""
