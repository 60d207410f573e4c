"""Shared, frozen data (Skeleton, Clip) and per-character postures (Pose)."""
from .skeleton import Skeleton
from .clip import Clip
from .pose import Pose, blend

__all__ = ["Skeleton", "Clip", "Pose", "blend"]
