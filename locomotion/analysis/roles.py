"""Roles from features, never from file names.

Questions, in order:
1. Too short to say anything (under MIN_ROLE_FRAMES frames): no role.
2. A clip with a long flight (JUMP_FLIGHT seconds, both feet off) that lifts the hips high
   (JUMP_RISE) is a `jump`, wherever it goes.
3. Does the root stay still (speed under STATIONARY_SPEED body heights a second)? Then it is a
   turn in place when it turns (|turn rate| > STATIONARY_TURN), else `idle`. A clip that
   moves is never idle, however short or irregular it is.
4. Which way does it travel relative to facing? `direction_class` (below). Forward clips are
   walks, runs or turns; the others take the role of their class (`diagonal_left`,
   `strafe_right`, `walk_back`, ...), so a diagonal never plays a forward state.
5. Forward and turning (|turn rate| > TURN_RATE): `turn_left` / `turn_right`.
6. Walk or run: a run has a sustained flight phase (RUN_FLIGHT of the frames), or its hips
   are lowest at mid-stance (a spring, `bounce` < -BOUNCE: a jog that keeps a foot down),
   where a walk vaults over the stance leg (highest at mid-stance, `bounce` > +BOUNCE). With
   neither clear, a cadence well above walking (RUN_CADENCE) or, for a clip too short for a
   stride, a speed above RUN_SPEED body heights a second. A walk on bent legs (leg bend
   over CROUCH_BEND) is a `crouch_walk`.

Direction classes by |direction| (travel relative to facing, degrees): forward up to 12.5
(straight walks measure 1-11), diagonal to 60 (the 15-35 degree "walk left/right" of some
datasets), strafe to 120, back-diagonal to 160, back beyond; the sign gives left/right.
"""
import math

import numpy as np

from .features import STATIONARY_SPEED, STATIONARY_TURN

# one-shot turns on the spot by angle, set by a sidecar (features say only left or right)
TURN_IN_PLACE_ROLES = ("turn_in_place_left_90", "turn_in_place_right_90",
                       "turn_in_place_left_180", "turn_in_place_right_180")
ROLES = ("idle", "walk", "run", "turn_left", "turn_right", "walk_back", "strafe_left",
         "strafe_right", "diagonal_left", "diagonal_right", "back_diagonal_left",
         "back_diagonal_right", "turn_in_place_left", "turn_in_place_right", "jump",
         "crouch_walk", "wave", "start_walk", "start_run", "stop_walk", "stop_run") + TURN_IN_PLACE_ROLES
# roles of clips for layers, set by a sidecar (standing still, features would call them idle)
UPPER_BODY_ROLES = ("wave",)
MIRROR_ROLE = {"turn_left": "turn_right", "turn_right": "turn_left",
               "strafe_left": "strafe_right", "strafe_right": "strafe_left",
               "diagonal_left": "diagonal_right", "diagonal_right": "diagonal_left",
               "back_diagonal_left": "back_diagonal_right",
               "back_diagonal_right": "back_diagonal_left",
               "turn_in_place_left": "turn_in_place_right",
               "turn_in_place_right": "turn_in_place_left"}
# played once: they need not loop (starts and stops: set by a sidecar, features would call
# them walks or runs)
ONE_SHOT_ROLES = ("jump", "start_walk", "start_run", "stop_walk", "stop_run") + TURN_IN_PLACE_ROLES
DIRECTION_CLASSES = ("forward", "diagonal_left", "diagonal_right", "strafe_left",
                     "strafe_right", "back_diagonal_left", "back_diagonal_right", "back")
# upper bounds of |direction| per class, radians
FORWARD_MAX = math.radians(12.5)
DIAGONAL_MAX = math.radians(60.0)
STRAFE_MAX = math.radians(120.0)
BACK_DIAGONAL_MAX = math.radians(160.0)
CANONICAL = {"forward": 0.0, "diagonal_left": math.radians(30), "diagonal_right": -math.radians(30),
             "strafe_left": math.pi / 2, "strafe_right": -math.pi / 2,
             "back_diagonal_left": math.radians(140), "back_diagonal_right": -math.radians(140),
             "back": math.pi}
CLASS_ROLE = {"back": "walk_back"}   # the other non-forward classes are their own role
TURN_RATE = 0.12       # rad/s (~7 deg/s): straight mocap walks and runs stay under 0.06
RUN_FLIGHT = 0.05      # share of frames in sustained flight (see features.flight_fraction)
BOUNCE = 0.01          # body heights: hips this much lower (run) / higher (walk) at mid-stance
RUN_CADENCE = 2.7      # steps per second: clearly quicker than walking (fast walks reach 2.3)
RUN_SPEED = 1.3        # body heights per second (~2.2 m/s): only for clips without a stride
MIN_ROLE_FRAMES = 8    # shorter clips take no role
JUMP_FLIGHT = 0.25     # s: a jump's flight lasts this long (a run's mostly about 0.1 s)
JUMP_RISE = 0.1        # body heights the hips rise above their median in a jump (runs: < 0.08)
CROUCH_BEND = 0.08     # leg bend (features.leg_bend) of a crouch walk (a walk's: ~0.02)
DIRECTION_STEP = math.radians(10.0)  # representatives' fit (see `fit`)
SEAM_STEP = 0.25


def direction_class(direction):
    a = abs(direction)
    side = "left" if direction > 0 else "right"
    if a <= FORWARD_MAX:
        return "forward"
    if a <= DIAGONAL_MAX:
        return f"diagonal_{side}"
    if a <= STRAFE_MAX:
        return f"strafe_{side}"
    if a <= BACK_DIAGONAL_MAX:
        return f"back_diagonal_{side}"
    return "back"


def is_run(ann):
    if ann.flight >= RUN_FLIGHT or ann.bounce < -BOUNCE:
        return True
    if ann.bounce > BOUNCE:
        return False
    if len(ann.key_times):
        return ann.cadence > RUN_CADENCE
    return ann.speed > RUN_SPEED * ann.body_height


def classify(ann, num_frames=None):
    """The role one annotation fits, or None (too short)."""
    if num_frames is not None and num_frames < MIN_ROLE_FRAMES:
        return None
    if ann.longest_flight >= JUMP_FLIGHT and ann.rise >= JUMP_RISE:
        return "jump"
    if ann.speed < STATIONARY_SPEED * ann.body_height:
        if abs(ann.turn_rate) > STATIONARY_TURN:
            return "turn_in_place_left" if ann.turn_rate > 0 else "turn_in_place_right"
        return "idle"
    cls = direction_class(ann.direction)
    if cls != "forward":
        return CLASS_ROLE.get(cls, cls)
    if abs(ann.turn_rate) > TURN_RATE:
        return "turn_left" if ann.turn_rate > 0 else "turn_right"
    if is_run(ann):
        return "run"
    return "crouch_walk" if ann.leg_bend > CROUCH_BEND else "walk"


def canonical_direction(role):
    if role in ("idle", "walk", "run", "turn_left", "turn_right", "jump", "crouch_walk") or \
            role in ONE_SHOT_ROLES or \
            role.startswith("turn_in") or role in UPPER_BODY_ROLES:
        return 0.0
    return CANONICAL["back" if role == "walk_back" else role]


def _warning(clip, code, message):
    return {"clip": clip, "code": code, "message": message}


def fit(it, canon, median_speed):
    """How well a clip fits its role, as a sort key (smaller is better): can it loop; its
    direction off the role's canonical one, in steps of DIRECTION_STEP; its seam error, in
    steps of SEAM_STEP body heights; its speed off the role's median. The steps make the
    earlier questions decide only real differences: a clip 3 degrees off is as forward as one
    2 degrees off, and then the more typical speed wins."""
    off = abs(math.remainder(it["direction"] - canon, 2 * math.pi))
    return (not it["loopable"], int(off / DIRECTION_STEP), int(it["seam"] / SEAM_STEP),
            abs(it["speed"] - median_speed))


def representatives(items):
    """({role: name}, [(role, warning), ...]) from dicts with name, role, speed, direction,
    loopable and seam (seam error as a share of body height). Per role the best `fit`; a
    file name decides only an exact tie, which is reported."""
    by_role = {}
    for it in sorted(items, key=lambda it: it["name"]):
        if it["role"] is not None:
            by_role.setdefault(it["role"], []).append(it)
    out, warnings = {}, []
    for role in ROLES:
        group = by_role.get(role)
        if not group:
            continue
        med = float(np.median([it["speed"] for it in group]))
        canon = canonical_direction(role)

        def key(it):
            return fit(it, canon, med)

        ranked = sorted(group, key=lambda it: (key(it), it["name"]))
        out[role] = ranked[0]["name"]
        if len(ranked) > 1 and key(ranked[0]) == key(ranked[1]):
            warnings.append((role, _warning(ranked[0]["name"], "tie", f"{role}: "
                            f"{ranked[0]['name']} and {ranked[1]['name']} fit it equally; "
                            "the file name chose")))
        if not ranked[0]["loopable"] and role not in ONE_SHOT_ROLES:
            warnings.append((role, _warning(ranked[0]["name"], "role_not_loopable",
                            f"{role}: no clip with this role can loop (no full stride); a "
                            "looping state plays it with an inertialized seam")))
    return out, warnings
