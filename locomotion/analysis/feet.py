"""Which joints are the feet, and which joints pair up left/right.

Names first (any common convention: `LeftFoot`, `Foot_L`, `lAnkle`, `LeftToeBase`, `Toes_R`,
`mixamorig:LeftFoot`, `Bip01 L Foot`, `foot.l`), then the topology: the two leg chains are the
branches below the hips that reach lowest, the ankle ends the second of the chain's two longest
bones (thigh, shin), and the side comes from the geometry (left = up x forward, forward being
where the toes point). Nothing here assumes a bone or facing axis in a joint's local frame.
"""
import re

import numpy as np

from ..errors import LocomotionError
from ..io.bvh import body_root

LEFT_TOKENS = {"left", "l", "lft", "lt"}
RIGHT_TOKENS = {"right", "r", "rgt", "rt"}
ANKLE_TOKENS = {"foot", "ankle", "feet"}
TOE_PREFIXES = ("toe", "ball")
_TOKEN = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")


def tokens(name):
    """'mixamorig:LeftToeBase' -> ['mixamorig', 'left', 'toe', 'base']; 'lAnkle' -> ['l', 'ankle']."""
    return [t.lower() for t in _TOKEN.findall(name)]


def side_of(name):
    """'left', 'right' or None from a joint name."""
    t = set(tokens(name))
    left, right = bool(t & LEFT_TOKENS), bool(t & RIGHT_TOKENS)
    return "left" if left and not right else "right" if right and not left else None


def _unsided(name):
    """The name with its side token removed, for matching a joint with its opposite."""
    return " ".join(t for t in tokens(name) if t not in LEFT_TOKENS | RIGHT_TOKENS)


def is_toe(name):
    return any(t.startswith(TOE_PREFIXES) for t in tokens(name))


def _is_ankle(name):
    t = tokens(name)
    return bool(set(t) & ANKLE_TOKENS) and not is_toe(name) and "end" not in t


def _descendants(skeleton, j):
    """Joints below j (parent-before-child order means one forward pass finds them all)."""
    inside = np.zeros(skeleton.num_joints, bool)
    inside[j] = True
    for k in range(j + 1, skeleton.num_joints):
        inside[k] = inside[skeleton.parents[k]]
    inside[j] = False
    return np.nonzero(inside)[0]


def _toe_below(skeleton, ankle):
    """The toe joint under an ankle: a toe-named descendant nearest to it, else its first
    child, else the ankle itself (a foot with no toe joint)."""
    below = _descendants(skeleton, ankle)
    named = [int(k) for k in below if is_toe(skeleton.names[k])]
    if named:
        return min(named, key=lambda k: len(skeleton.chain(k, ankle)))
    kids = skeleton.children(ankle)
    return kids[0] if kids else ankle


def _feet_by_name(skeleton):
    hips = body_root(skeleton)
    below = set(int(k) for k in _descendants(skeleton, hips))
    feet = {}
    for side in ("left", "right"):
        ankles = [j for j in sorted(below) if _is_ankle(skeleton.names[j])
                  and side_of(skeleton.names[j]) == side]
        if not ankles:
            toes = [j for j in sorted(below) if is_toe(skeleton.names[j])
                    and side_of(skeleton.names[j]) == side]
            if not toes:
                return None
            ankles = [int(skeleton.parents[toes[0]])]
        ankle = ankles[0]  # the highest in the hierarchy: 'LeftFoot' before 'LeftFootIndex'
        feet[side] = (ankle, _toe_below(skeleton, ankle))
    return feet if feet["left"][0] != feet["right"][0] else None


def _leg_chain(skeleton, start, heights):
    """Longest-reaching path from `start` down to its lowest leaf."""
    below = [start] + [int(k) for k in _descendants(skeleton, start)]
    leaf = min(below, key=lambda k: heights[k])
    return skeleton.chain(leaf, start)


def _ankle_of(skeleton, chain):
    """The ankle ends the later of the chain's two longest bones (thigh and shin)."""
    lengths = np.linalg.norm(skeleton.offsets[chain], axis=1)
    lengths[0] = 0.0  # the chain's first bone joins it to the hips
    two = np.sort(np.argsort(lengths)[-2:])
    return chain[int(two[1])]


def _feet_by_topology(skeleton, positions):
    hips = body_root(skeleton)
    heights = positions[0, :, 1]
    branches = skeleton.children(hips)
    if len(branches) < 2:
        raise LocomotionError("feet", "no two leg chains below the hips")
    lowest = {b: min(heights[[b] + list(_descendants(skeleton, b))]) for b in branches}
    legs = sorted(branches, key=lambda b: lowest[b])[:2]
    found = []
    for b in legs:
        chain = _leg_chain(skeleton, b, heights)
        if len(chain) < 3:
            raise LocomotionError("feet", f"leg chain from {skeleton.names[b]} is too short")
        ankle = _ankle_of(skeleton, chain)
        found.append((ankle, _toe_below(skeleton, ankle)))
    # Side from geometry: forward is where the toes point (or the hips travel), left = up x forward.
    a0, t0 = found[0]
    a1, t1 = found[1]
    fwd = (positions[:, t0] - positions[:, a0]) + (positions[:, t1] - positions[:, a1])
    fwd = fwd.mean(axis=0)
    if np.hypot(fwd[0], fwd[2]) < 1e-9:
        fwd = positions[-1, hips] - positions[0, hips]
    left_dir = np.array([fwd[2], 0.0, -fwd[0]])
    d = ((positions[:, a0] - positions[:, a1]) @ left_dir).mean()
    left, right = (found[0], found[1]) if d >= 0 else (found[1], found[0])
    return {"left": left, "right": right}


def find_feet(skeleton, positions):
    """{"left": (ankle, toe), "right": (ankle, toe)} joint indices. `positions` (F, J, 3) are the
    clip's world joint positions, Y up, used only when the names say nothing."""
    return _feet_by_name(skeleton) or _feet_by_topology(skeleton, positions)


def side_pairs(skeleton):
    """(J,) int: each joint's left/right counterpart by name (itself for a centre joint)."""
    partner = np.arange(skeleton.num_joints)
    by_key = {}
    for j, n in enumerate(skeleton.names):
        s = side_of(n)
        if s:
            by_key.setdefault((s, _unsided(n)), j)
    for (s, key), j in by_key.items():
        other = by_key.get(("right" if s == "left" else "left", key))
        if other is not None:
            partner[j] = other
    return partner


SPAN_SHARE = 0.05   # a left-right pair spans at least this share of the hips-to-ankle length


def lateral_pairs(skeleton, feet, positions=None):
    """(left, right) joint pairs spanning the body sideways, used for facing: down the legs
    from the hips, the first pair of joints apart by a real span (CMU's LHipJoint/RHipJoint
    sit on the hips, its upper legs do not), and of the upper body's name pairs the uppermost
    that spans (shoulders, else upper arms). Spans are measured in `positions` (F, J, 3) when
    given, else in the rest offsets; two joints on one point never make a pair."""
    hips = body_root(skeleton)
    legs = [skeleton.chain(feet[s][0], hips) for s in ("left", "right")]
    pts = positions[0] if positions is not None else _rest_positions(skeleton)
    leg_len = max(float(np.linalg.norm(pts[feet["left"][0]] - pts[hips])), 1e-9)

    def spans(a, b):
        return a != b and float(np.linalg.norm(pts[a] - pts[b])) > SPAN_SHARE * leg_len

    pairs = []
    for a, b in zip(legs[0][1:], legs[1][1:]):
        if spans(a, b):
            pairs.append((a, b))
            break
    leg_joints = set(legs[0][1:]) | set(legs[1][1:])
    partner = side_pairs(skeleton)
    best = None
    for j in range(skeleton.num_joints):
        p = int(partner[j])
        if p == j or j in leg_joints or side_of(skeleton.names[j]) != "left" or not spans(j, p):
            continue
        depth = len(skeleton.chain(j))
        if best is None or depth < best[0]:
            best = (depth, (j, p))
    if best is not None:
        pairs.append(best[1])
    return pairs


def _rest_positions(skeleton):
    pos = np.zeros((skeleton.num_joints, 3))
    for j in range(1, skeleton.num_joints):
        pos[j] = pos[skeleton.parents[j]] + skeleton.offsets[j]
    return pos
