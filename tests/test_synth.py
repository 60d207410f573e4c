"""The procedural built-in clips: reproducible, loopable, feet planted, human timing."""
import math

import numpy as np
import pytest

from locomotion import quat, synth
from locomotion.io import bvh
from locomotion.synth.skeleton import HEEL

from conftest import ASSETS

SPECS = synth.specs()
GAITS = [n for n in synth.LOOPS if n != "idle"]
GROUND_TOL = 0.003      # m: a planted foot's contact point sits this close to y = 0
BALL_HEIGHT = 0.025     # toe joint (ball of the foot) height when the foot is flat


@pytest.fixture(scope="module")
def clips():
    return {n: bvh.load(ASSETS / f"{n}.bvh") for n in synth.NAMES}


@pytest.fixture(scope="module")
def world(clips):
    """Per clip: world joint rotations and positions, and per foot the heel point and toe joint."""
    out = {}
    for name, clip in clips.items():
        rot, pos = clip.global_transforms()
        sk = clip.skeleton
        feet = {}
        for side, prefix in (("left", "Left"), ("right", "Right")):
            a, t = sk.index(f"{prefix}Foot"), sk.index(f"{prefix}ToeBase")
            feet[side] = (pos[:, a] + quat.rotate(rot[:, a], HEEL), pos[:, t])
        out[name] = (rot, pos, feet)
    return out


def contact_mask(name, side):
    spec = SPECS[name]
    m = np.zeros(spec["frames"], bool)
    for b, e in spec["contacts"][side]:
        m[b:e] = True
    return m


def test_regenerating_gives_the_committed_files(tmp_path):
    synth.write_all(tmp_path)
    for name in synth.NAMES:
        assert (tmp_path / f"{name}.bvh").read_bytes() == (ASSETS / f"{name}.bvh").read_bytes(), name


def test_skeleton_is_a_175m_human_in_metres_facing_z(clips):
    clip = clips["walk"]
    sk = clip.skeleton
    assert clip.units == "m" and clip.up_axis == "Y" and 20 <= sk.num_joints <= 30
    for n in ("Hips", "Spine", "Neck", "Head", "LeftArm", "RightForeArm", "LeftUpLeg",
              "RightLeg", "LeftFoot", "RightToeBase"):
        sk.index(n)
    assert sk.names[0] == "Hips" and len(sk.channels[0]) == 6
    assert all(sk.channels[j] == ("Zrotation", "Xrotation", "Yrotation") for j in range(1, sk.num_joints))
    # rest pose: head top at 1.75 m over the soles, left hand at +X, toes at +Z
    rest = bvh.load(ASSETS / "walk.bvh").frames(0, 1)
    rest = type(rest)(sk, np.tile([1.0, 0, 0, 0], (1, sk.num_joints, 1)), sk.offsets[None], rest.frame_time)
    p = rest.global_positions(end_sites=True)[0]
    sites = p[sk.num_joints:]
    heel_y = p[sk.index("LeftFoot"), 1] + HEEL[1]
    assert sites[:, 1].max() - heel_y == pytest.approx(1.75, abs=0.01)
    assert p[sk.index("LeftHand"), 0] > 0.5 and p[sk.index("RightHand"), 0] < -0.5
    assert p[sk.index("LeftToeBase"), 2] > p[sk.index("LeftFoot"), 2] + 0.1


@pytest.mark.parametrize("name", synth.LOOPS)
def test_last_frame_is_first_frame_moved_by_one_cycle(name, world):
    rot, pos, _ = world[name]

    def body_local(f):
        yaw = quat.yaw(rot[f, 0])
        rel = pos[f] - pos[f, 0] * np.array([1.0, 0.0, 1.0])
        return quat.rotate(quat.from_yaw(-yaw), rel)

    assert np.abs(body_local(-1) - body_local(0)).max() < 1e-4
    spec = SPECS[name]
    turned = quat.yaw(rot[-1, 0]) - quat.yaw(rot[0, 0])
    turned = (turned + math.pi) % (2 * math.pi) - math.pi
    duration = (spec["frames"] - 1) * spec["frame_time"]
    assert turned == pytest.approx(spec["turn_rate"] * duration, abs=1e-4)


@pytest.mark.parametrize("name", synth.NAMES)
def test_planted_feet_do_not_slide_and_touch_the_ground(name, world):
    _, _, feet = world[name]
    for side, (heel, toe) in feet.items():
        on = contact_mask(name, side)
        assert on.any()
        both = on[:-1] & on[1:]
        heel_step = np.linalg.norm(np.diff(heel, axis=0), axis=1)[both]
        toe_step = np.linalg.norm(np.diff(toe, axis=0), axis=1)[both]
        # the foot turns about its heel after strike, about the ball before lift: the pivot is still
        assert np.minimum(heel_step, toe_step).max() < 0.002, (side, np.minimum(heel_step, toe_step).max())
        sole = np.minimum(heel[:, 1], toe[:, 1] - BALL_HEIGHT)
        assert np.abs(sole[on]).max() < GROUND_TOL
        assert heel[:, 1].min() > -GROUND_TOL and toe[:, 1].min() > BALL_HEIGHT - GROUND_TOL


@pytest.mark.parametrize("name", GAITS)
def test_swinging_foot_leaves_the_ground(name, world):
    """Contacts are clear: away from lift-off and strike, the swing foot is well off the ground."""
    _, _, feet = world[name]
    for side, (heel, toe) in feet.items():
        off = ~contact_mask(name, side)
        core = off & np.roll(off, 3) & np.roll(off, -3)
        sole = np.minimum(heel[:, 1], toe[:, 1] - BALL_HEIGHT)
        assert core.any() and sole[core].min() > 0.01


def test_run_has_a_flight_phase(world):
    _, _, feet = world["run"]
    lowest = np.minimum.reduce([np.minimum(h[:, 1], t[:, 1] - BALL_HEIGHT) for h, t in feet.values()])
    assert (lowest > 0.01).sum() >= 4
    assert SPECS["run"]["flight"] and not SPECS["walk"]["flight"]


@pytest.mark.parametrize("name", GAITS)
def test_speed_and_direction_from_root_travel(name, world):
    rot, pos, _ = world[name]
    spec = SPECS[name]
    duration = (spec["frames"] - 1) * spec["frame_time"]
    travel = (pos[-1, 0] - pos[0, 0])[[0, 2]]
    turn = spec["turn_rate"] * duration
    # on an arc the chord is 2 R sin(turn / 2) of the arc length R * turn
    arc_over_chord = 1.0 if turn == 0 else (turn / 2) / math.sin(turn / 2)
    assert np.linalg.norm(travel) * arc_over_chord / duration == pytest.approx(spec["speed"], rel=0.01)
    facing = quat.yaw(rot[0, 0])
    heading = math.atan2(travel[0], travel[1]) - turn / 2   # chord direction = mid-arc heading
    rel = (heading - facing - spec["direction"] + math.pi) % (2 * math.pi) - math.pi
    assert abs(rel) < math.radians(8)   # the pelvis itself turns a few degrees with the legs


def lift_frames(heel, toe):
    """Frames where the sole (the lower of heel and ball) rises 4 mm off the ground."""
    up = np.minimum(heel[:, 1], toe[:, 1] - BALL_HEIGHT) > 0.004
    return [f for f in range(1, len(up)) if up[f] and not up[f - 1]]


@pytest.mark.parametrize("name", GAITS)
def test_cadence_from_foot_lift_offs(name, world):
    _, _, feet = world[name]
    spec = SPECS[name]
    right, left = lift_frames(*feet["right"]), lift_frames(*feet["left"])
    assert len(right) == 1 and len(left) == 1
    assert right[0] <= 3   # cycles begin at a right-foot lift-off
    cadence = 1.0 / ((left[0] - right[0]) * spec["frame_time"])   # one step per half cycle
    assert cadence == pytest.approx(spec["cadence"], rel=0.03)


def test_timing_and_stride_are_in_human_ranges():
    walk, run = SPECS["walk"], SPECS["run"]
    assert 1.8 <= walk["cadence"] <= 2.0 and 1.35 <= walk["stride_length"] <= 1.55
    assert walk["speed"] == pytest.approx(1.4, rel=0.05) and run["speed"] == pytest.approx(3.5, rel=0.05)
    assert 2.6 <= run["cadence"] <= 3.0
    assert SPECS["walk_turn_left"]["turn_rate"] > 0 > SPECS["walk_turn_right"]["turn_rate"]
    assert SPECS["walk_back"]["direction"] == pytest.approx(math.pi)
    assert SPECS["strafe_left"]["direction"] == pytest.approx(math.pi / 2)
    assert SPECS["strafe_right"]["direction"] == pytest.approx(-math.pi / 2)
    for name in GAITS:
        s = SPECS[name]
        k = s["key_times"]
        # R lift, R down, L lift, L down, next R lift: in time order for walks; a run
        # (flight) has L down < L lift < R down
        order = [0, 3, 2, 1, 4] if s["flight"] else [0, 1, 2, 3, 4]
        assert [k[i] for i in order] == sorted(k) and len(set(k)) == 5
        # cycles begin at a right-foot lift-off: frame 0 is the last frame the right foot is down
        assert s["contacts"]["right"][0] == [0, 1] and s["events"]["right_lift"] == 0.0


@pytest.mark.parametrize("name", synth.NAMES)
def test_knees_bend_forward_and_never_lock(name, clips, world):
    rot, pos, _ = world[name]
    sk = clips[name].skeleton
    for prefix in ("Left", "Right"):
        hip, knee, ankle = (pos[:, sk.index(prefix + n)] for n in ("UpLeg", "Leg", "Foot"))
        foot_fwd = quat.rotate(rot[:, sk.index(prefix + "Foot")], [0.0, 0.0, 1.0])
        foot_fwd[:, 1] = 0.0
        bulge = knee - 0.5 * (hip + ankle)
        assert ((bulge * foot_fwd).sum(axis=1) > 0.005).all()   # knee ahead of the hip-ankle line
        thigh, shin = knee - hip, ankle - knee
        cos = (thigh * shin).sum(1) / np.linalg.norm(thigh, axis=1) / np.linalg.norm(shin, axis=1)
        flex = np.degrees(np.arccos(np.clip(cos, -1, 1)))
        assert flex.min() > 5 and flex.max() < 130


def test_arms_swing_opposite_to_the_legs(clips, world):
    rot, pos, feet = world["walk"]
    sk = clips["walk"].skeleton
    hand_z = {s: pos[:, sk.index(f"{p}Hand"), 2] - pos[:, 0, 2] for s, p in (("left", "Left"), ("right", "Right"))}
    ankle_z = {s: pos[:, sk.index(f"{p}Foot"), 2] - pos[:, 0, 2] for s, p in (("left", "Left"), ("right", "Right"))}
    # the left hand is ahead when the right foot is ahead, and vice versa
    lead_r = ankle_z["right"] - ankle_z["left"]
    lead_l_hand = hand_z["left"] - hand_z["right"]
    assert np.corrcoef(lead_r, lead_l_hand)[0, 1] > 0.8


def test_idle_stands_still_and_breathes(world):
    rot, pos, feet = world["idle"]
    for heel, toe in feet.values():
        assert np.ptp(heel, axis=0).max() < 1e-5 and np.ptp(toe, axis=0).max() < 1e-5
    hips = pos[:, 0]
    assert 0.005 < np.ptp(hips[:, 0]) < 0.05   # weight shift, not a stroll
    assert np.ptp(pos[:, :, 1], axis=0).max() > 0.002   # something moves (chest, shoulders)


@pytest.mark.parametrize("name, strike_toe_up, lift_toe_up", [("walk", True, False), ("run", True, False),
                                                              ("walk_back", False, True)])
def test_feet_roll_heel_to_toe(name, strike_toe_up, lift_toe_up, clips, world):
    """Forwards the heel strikes (toe up) and the ball pushes off (heel up); backwards the
    roll reverses. Pitch is read from the foot's world forward axis."""
    rot, _, _ = world[name]
    sk = clips[name].skeleton
    spec = SPECS[name]
    strike = spec["contacts"]["right"][1][0]
    foot = sk.index("RightFoot")
    fwd = quat.rotate(rot[:, foot], [0.0, 0.0, 1.0])
    pitch = np.degrees(np.arcsin(np.clip(fwd[:, 1], -1, 1)))   # + = toe up
    assert (pitch[strike] > 5) == strike_toe_up and (pitch[strike] < -5) == (not strike_toe_up)
    assert (pitch[0] > 10) == lift_toe_up and (pitch[0] < -10) == (not lift_toe_up)
    flat = strike + int(0.3 * (spec["frames"] - 1 - strike))   # foot flat between the rolls
    assert abs(pitch[flat] - pitch[flat + 1]) < 1e-6 and abs(pitch[flat]) < 1
