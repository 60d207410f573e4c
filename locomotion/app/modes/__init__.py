"""Demo modes, in the order M cycles through them (the first is the default)."""
from .ccd import CCDIK
from .crowd import CrowdMode
from .fk import ForwardKinematics
from .keyframes import KeyframePlayback
from .locomotion import Locomotion
from .motion_interp import MotionInterpolation
from .playback import Playback
from .posture_interp import PostureInterpolation
from .transition import Transition

MODES = [Locomotion, Playback, KeyframePlayback, ForwardKinematics, CCDIK, PostureInterpolation,
         MotionInterpolation, Transition, CrowdMode]
