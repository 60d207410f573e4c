"""Demo modes, in the order M cycles through them (the first is the default)."""
from .locomotion import Locomotion

MODES = [Locomotion]
