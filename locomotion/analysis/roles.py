"""Roles from features, never from file names.

Order of the questions: is it a cycle of steps at all (else idle); does it turn on the spot;
which way does it travel relative to facing (backward, left, right); does it turn; is it a run.
A run is a gait with a flight phase; a gait without one but quicker than people walk (cadence
above RUN_CADENCE) counts as a run too (a slow, shuffling jog keeps double support).
"""
import numpy as np

from .features import STATIONARY_SPEED

ROLES = ("idle", "walk", "run", "turn_left", "turn_right", "walk_back", "strafe_left",
         "strafe_right")
MIRROR_ROLE = {"turn_left": "turn_right", "turn_right": "turn_left",
               "strafe_left": "strafe_right", "strafe_right": "strafe_left"}
TURN_RATE = 0.12       # rad/s (~7 deg/s): straight mocap walks and runs stay under 0.06
RUN_FLIGHT = 0.05      # share of frames with both feet up
RUN_CADENCE = 2.25     # steps per second (135 a minute): quicker than people walk
SIDEWAYS = np.pi / 4   # travel more than 45 deg off facing is not forward


def classify(ann):
    """The role one annotation fits."""
    if not ann.locomotion:
        return "idle"
    turning = abs(ann.turn_rate) > TURN_RATE
    if turning and ann.speed < STATIONARY_SPEED * ann.body_height:
        return "turn_left" if ann.turn_rate > 0 else "turn_right"
    d = ann.direction
    if abs(d) > np.pi - SIDEWAYS:
        return "walk_back"
    if d > SIDEWAYS:
        return "strafe_left"
    if d < -SIDEWAYS:
        return "strafe_right"
    if turning:
        return "turn_left" if ann.turn_rate > 0 else "turn_right"
    if ann.flight >= RUN_FLIGHT or ann.cadence > RUN_CADENCE:
        return "run"
    return "walk"


def representatives(items):
    """{role: name} from (name, role, speed) triples: per role, the clip nearest the role's
    median speed (the most typical one), ties by name."""
    by_role = {}
    for name, role, speed in sorted(items):
        if role is not None:
            by_role.setdefault(role, []).append((name, speed))
    out = {}
    for role in ROLES:
        if role in by_role:
            med = float(np.median([s for _, s in by_role[role]]))
            out[role] = min(by_role[role], key=lambda c: (abs(c[1] - med), c[0]))[0]
    return out
