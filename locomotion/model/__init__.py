"""Shared, frozen data (Skeleton, Clip, Keyframes) and per-character postures (Pose)."""
from .arrays import frozen
from .skeleton import Skeleton
from .clip import Clip
from .pose import Pose, blend
from .keyframes import Keyframes

__all__ = ["Skeleton", "Clip", "Pose", "blend", "Keyframes", "frozen"]
