"""`annotate(clip)`: feet, contacts, ground, key times, cycle, blend windows and features.

Works on any clip: it analyses a metres, Y-up copy, and reports `ground` back in the clip's own
units (everything else is in seconds, metres, radians). `overrides` (a sidecar's parsed
fields, see `sidecar.py`) replace detection field by field, and later stages build on them:
overridden contacts give the key times, overridden key times the cycle and blend windows.
"""
from dataclasses import dataclass, field

import numpy as np

from ..io.bvh import body_root
from . import contacts as C
from . import features as FT
from . import key_times as K
from .feet import find_feet, lateral_pairs


@dataclass(frozen=True, eq=False)
class Annotation:
    """What the analysis found in one clip (see the module docstrings for definitions).

    feet         {"left": (ankle, toe), "right": (ankle, toe)} joint indices
    contacts     (F, 2) bool, columns (left, right)
    ground       floor height, units of the clip given
    key_times    (S, 5) seconds per full stride: R lift, R down, L lift, L down, next R lift
                 (a walk's row increases; a run's is R lift, L down, L lift, R down, R lift
                 in time: see key_times.py)
    cycle        (begin_s, end_s, seam_error_m): the stride that loops best
    blend        {"begin", "blend_end", "blend_begin", "end"} seconds
    speed        m/s along the hips' ground path over the clip
    turn_rate    rad/s, positive = counter-clockwise from above = turning left
    direction    travel direction relative to facing: 0 forward, +pi/2 left, +-pi backward
    cadence      steps per second (two per stride); stride_length metres per stride
    locomotion   a travelling or turning cycle of steps (False: stationary, e.g. idle)
    flight       share of frames in sustained flight, both feet off (> 0: a run)
    bounce       hips at mid-stance relative to the stance's ends, body heights (< 0: a run)
    body_height  metres, the clip's first-frame height
    leg_bend     1 - the straighter leg's median hip-ankle span per leg length (> 0.1: crouched)
    longest_flight  seconds of the longest flight, both feet off (a jump's, not a run's)
    rise         the hips' highest point above their median, body heights (a jump's flight)
    loop         the last frame repeats the first (events are then found across the seam,
                 and a stride, the cycle and blend times may pass the duration D: t - D)
    """
    feet: dict
    contacts: np.ndarray
    ground: float
    key_times: np.ndarray
    cycle: tuple
    blend: dict
    speed: float
    turn_rate: float
    direction: float
    cadence: float
    stride_length: float
    locomotion: bool
    flight: float = 0.0
    bounce: float = 0.0
    body_height: float = 0.0
    leg_bend: float = 0.0
    longest_flight: float = 0.0
    rise: float = 0.0
    frame_time: float = 1.0 / 30.0
    loop: bool = False
    overridden: tuple = field(default=())


@dataclass(frozen=True, eq=False)
class Analysis:
    """An annotation with the trajectory the library keeps (metres, Y-up)."""
    ann: Annotation
    traj_pos: np.ndarray   # (F, 3) hips projected to y = 0
    traj_yaw: np.ndarray   # (F,) facing yaw, unwrapped


def annotate(clip, overrides=None):
    return analyse(clip, overrides).ann


def metric_positions(clip):
    """(F, J, 3) joints and (F, E, 3) end sites of the clip in metres, Y up."""
    m = clip if (clip.units == "m" and clip.up_axis == "Y") else clip.to_metres_y_up()
    allp = m.global_positions(end_sites=True)
    J = clip.skeleton.num_joints
    return m, allp[:, :J], allp[:, J:]


def _toe_sites(skeleton, feet):
    """End sites hanging below the toe joints (toe tips), for the ground estimate."""
    toes = {feet["left"][1], feet["right"][1]}
    return [i for i, p in enumerate(skeleton.site_parents) if int(p) in toes]


def analyse(clip, overrides=None):
    """Annotation plus ground trajectory and facing of one clip."""
    o = dict(overrides or {})
    m, pos, sites = metric_positions(clip)
    sk, dt, F = clip.skeleton, clip.frame_time, clip.num_frames
    height = m.height()
    feet = o.get("feet") or find_feet(sk, pos)
    if "contacts" in o:
        contacts = C.from_ranges(o["contacts"], F)
    else:
        contacts = C.detect(pos, feet, dt, height)[0]
    ground_m = o["ground"] if "ground" in o else C.ground_height(
        pos, feet, sites[:, _toe_sites(sk, feet)])
    traj = FT.ground_trajectory(pos, body_root(sk))
    yaw = FT.facing_yaw(pos, lateral_pairs(sk, feet, pos), dt, feet, contacts)
    loop = K.is_loop(pos, traj, yaw, dt, height)
    keys = np.asarray(o["key_times"], float).reshape(-1, 5) if "key_times" in o \
        else K.strides(contacts, dt, loop)
    cycle = tuple(o["cycle"]) if "cycle" in o else K.best_cycle(keys, pos, traj, yaw, dt, loop)
    blend = dict(o["blend"]) if "blend" in o else K.blend_windows(keys, cycle, clip.duration)
    span = (int(round(keys[0, 0] / dt)), int(round(keys[-1, 4] / dt))) \
        if len(keys) and not loop else None   # a loop's ends are at the same phase already
    speed, turn, direction = FT.travel(traj, yaw, dt, span)
    if speed < FT.STATIONARY_SPEED * height:
        direction = 0.0   # swaying on the spot has no direction of travel
    speed, turn = float(o.get("speed", speed)), float(o.get("turn_rate", turn))
    cadence, stride = FT.gait_rhythm(keys, traj, dt)
    ann = Annotation(
        feet={"left": tuple(int(j) for j in feet["left"]),
              "right": tuple(int(j) for j in feet["right"])},
        contacts=contacts, ground=float(ground_m) / clip.scale_to_metres, key_times=keys,
        cycle=(float(cycle[0]), float(cycle[1]), float(cycle[2])),
        blend={k: float(v) for k, v in blend.items()},
        speed=speed, turn_rate=turn,
        direction=float(o.get("direction", direction)),
        cadence=float(o.get("cadence", cadence)),
        stride_length=float(o.get("stride_length", stride)),
        locomotion=bool(o.get("locomotion", FT.is_locomotion(len(keys), speed, turn, height))),
        flight=FT.flight_fraction(contacts, dt),
        bounce=FT.stance_bounce(pos[:, body_root(sk), 1], contacts, loop, height),
        body_height=float(height), leg_bend=FT.leg_bend(pos, sk, feet),
        longest_flight=FT.longest_flight(contacts, dt),
        rise=FT.hip_rise(pos[:, body_root(sk), 1], height), frame_time=dt, loop=loop,
        overridden=tuple(sorted(o)))
    for a in (contacts, keys, traj, yaw):
        a.flags.writeable = False
    return Analysis(ann, traj, yaw)
