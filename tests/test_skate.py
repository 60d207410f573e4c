"""Foot skate (issue 5's measure) and contact speed: hand-made feet with known answers, the
built-in clips, the raw mocap (about 19 cm/s by the issue) and a naive crossfade (55-80 cm/s
inside its window by the issue)."""
import numpy as np
import pytest

from conftest import mocap_files, needs_mocap
from locomotion import ClipLibrary
from locomotion.analysis import contact_speed, foot_skate, library_ground
from locomotion.analysis.skate import trace_contact_speed, trace_feet, trace_skate
from locomotion.errors import LocomotionError
from locomotion.io import bvh
from locomotion.library import make_clip

FEET = ((0, 1), (2, 3))   # (ankle, toe) left, right in the hand-made arrays
DT = 1 / 60


def feet_array(T):
    """(T, 4, 3): left ankle, left toe, right ankle, right toe, all standing still, height 1 m
    (band 3.5 cm): ankles 2 cm up, toes on the floor (ground 0)."""
    p = np.zeros((T, 4, 3))
    p[:, [0, 2], 1] = 0.02
    p[:, 1, 2] = p[:, 3, 2] = 0.15
    p[:, 2:, 0] = -0.2
    return p


@pytest.fixture(scope="module")
def builtin():
    return ClipLibrary.builtin()


def test_a_foot_sliding_on_the_floor_reads_its_speed_and_a_still_one_zero():
    p = feet_array(30)
    p[:, 0:2, 2] += 0.3 * DT * np.arange(30)[:, None]     # left foot slides at 0.3 m/s
    s = foot_skate(p, DT, FEET, 1.0)
    assert s.left == pytest.approx(0.3) and s.right == pytest.approx(0.0, abs=1e-12)
    assert s.frames == (30, 30) and s.mean == pytest.approx(0.15)
    assert s.summary(100) == {"left": pytest.approx(30), "right": pytest.approx(0, abs=1e-9),
                              "mean": pytest.approx(15), "frames": [30, 30]}
    # the same motion sampled half as often reads the same speed
    assert foot_skate(p[::2], 2 * DT, FEET, 1.0).left == pytest.approx(0.3)
    # the Annotation's dict form of the feet is accepted
    assert foot_skate(p, DT, {"left": (0, 1), "right": (2, 3)}, 1.0).left == pytest.approx(0.3)


def test_the_slower_point_is_measured_and_counts_only_near_the_ground():
    p = feet_array(20)
    p[:, 0, 2] += 1.0 * DT * np.arange(20)      # left heel swings forward at 1 m/s ...
    s = foot_skate(p, DT, FEET, 1.0)
    assert s.left == pytest.approx(0.0, abs=1e-12) and s.frames[0] == 20   # ... the toe holds
    p[:, 0, 1] = 0.10                            # the still point (now the heel) lifted out
    p[:, 0, 2] = 0.0
    p[:, 1, 2] = 0.15 + 0.5 * DT * np.arange(20)  # and the toe slides at 0.5 m/s
    s = foot_skate(p, DT, FEET, 1.0)
    assert s.frames[0] == 0 and np.isnan(s.left)  # slower point in the air: nothing counted
    assert s.mean == pytest.approx(0.0, abs=1e-12) and s.frames[1] == 20


def test_the_band_is_a_share_of_the_height_above_the_given_ground():
    p = feet_array(10)
    p[:, 0:2, 2] += 0.2 * DT * np.arange(10)[:, None]
    p[:, 0:2, 1] += 0.5                          # the whole left foot up on a 0.5 m step
    assert foot_skate(p, DT, FEET, 1.0).frames[0] == 0
    assert foot_skate(p, DT, FEET, 1.0, ground=0.5).left == pytest.approx(0.2)
    p[:, 0, 1], p[:, 1, 1] = 0.10, 0.035         # heel up, toe exactly at the band: counted
    assert foot_skate(p, DT, FEET, 1.0).frames[0] == 10
    assert foot_skate(p, DT, FEET, 0.99).frames[0] == 0     # band 3.47 cm
    assert foot_skate(p, DT, FEET, 2.0).frames[0] == 10


def test_frames_mask_restricts_the_count():
    p = feet_array(40)
    v = np.where(np.arange(40) < 20, 0.0, 0.4)
    p[:, 0:2, 2] += np.cumsum(v * DT)[:, None]
    late = np.arange(40) >= 25
    s = foot_skate(p, DT, FEET, 1.0, frames=late)
    assert s.frames == (15, 15) and s.left == pytest.approx(0.4)
    assert not s.counted[:25].any()


def test_contact_speed_counts_steps_inside_contacts_only():
    T = 30
    p = feet_array(T)
    p[:10, 0:2, 2] += np.linspace(-0.3, 0.0, 10)[:, None]   # approach, then planted at 0
    contacts = np.zeros((T, 2), bool)
    contacts[9:, 0] = True                                  # touch-down at frame 9
    contacts[:, 1] = True
    s = contact_speed(p, DT, FEET, contacts)
    assert s.left == pytest.approx(0.0, abs=1e-12) and s.frames == (T - 10, T - 1)
    p[15:, 0, 2] += 0.005 * np.arange(T - 15)                # the ankle creeps 0.3 m/s
    assert contact_speed(p, DT, FEET, contacts).left == pytest.approx(0.0, abs=1e-12)
    assert contact_speed(p, DT, FEET, contacts, point="ankle").left == \
        pytest.approx(0.3 * 14 / 20)
    p[:, 3, 1] += 0.001 * np.arange(T)                       # the right toe rises 6 cm/s
    assert contact_speed(p, DT, FEET, contacts, point="toe").right == pytest.approx(0.06)
    assert contact_speed(p, DT, FEET, contacts, point="toe", horizontal=True).right == \
        pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("call, field", [
    (lambda p: foot_skate(p[..., :2], DT, FEET, 1.0), "joints"),
    (lambda p: foot_skate(p, 0.0, FEET, 1.0), "dt"),
    (lambda p: foot_skate(p, DT, ((0, 1), (2, 9)), 1.0), "feet"),
    (lambda p: foot_skate(p, DT, ((0, 1),), 1.0), "feet"),
    (lambda p: foot_skate(p, DT, "left", 1.0), "feet"),
    (lambda p: foot_skate(p, DT, FEET, 0.0), "height"),
    (lambda p: foot_skate(p, DT, FEET, 1.0, frames=np.ones(3, bool)), "frames"),
    (lambda p: contact_speed(p, DT, FEET, np.ones((5, 3), bool)), "contacts"),
    (lambda p: contact_speed(p, DT, FEET, np.ones((10, 2), bool), point="heel"), "point"),
])
def test_bad_inputs_name_the_field(call, field):
    with pytest.raises(LocomotionError) as e:
        call(feet_array(10))
    assert e.value.where == field


def test_trace_helpers_find_toes_by_name_and_measure(builtin):
    lc = builtin.get("walk")
    names = np.array(builtin.skeleton.names)
    trace = {"t": np.arange(1, lc.clip.num_frames + 1) * lc.clip.frame_time,
             "joints": lc.clip.global_positions(), "joint_names": names,
             "feet": np.array([lc.ann.feet["left"][0], lc.ann.feet["right"][0]]),
             "height": np.array(lc.ann.body_height), "contacts": lc.ann.contacts}
    assert trace_feet(trace) == (lc.ann.feet["left"], lc.ann.feet["right"])
    assert names[trace_feet(trace)[0][1]] == "LeftToeBase"
    ground = library_ground(builtin)
    assert ground == pytest.approx(lc.ann.ground, abs=1e-6)
    direct = foot_skate(trace["joints"], lc.clip.frame_time, lc.ann.feet, lc.ann.body_height,
                        ground)
    assert trace_skate(trace, ground).mean == direct.mean
    assert trace_contact_speed(trace).mean == contact_speed(
        trace["joints"], lc.clip.frame_time, lc.ann.feet, lc.ann.contacts).mean


def test_builtin_clips_standing_is_zero_and_the_walk_is_low(builtin):
    def skate(role):
        lc = builtin.get(role)
        return foot_skate(lc.clip.global_positions(), lc.clip.frame_time, lc.ann.feet,
                          lc.ann.body_height, lc.ann.ground)
    idle = skate("idle")
    assert idle.mean < 1e-6 and idle.frames == (idle.speed.shape[0],) * 2
    walk = skate("walk")
    # planted mid-stance frames read exactly 0; what remains is the heel rocker (the ankle
    # travels as the foot rolls onto its heel, toe still up) and the toe's lift-off
    assert walk.mean < 0.12 and walk.frames[0] > 0.5 * walk.speed.shape[0]
    assert np.median(walk.speed[walk.counted]) < 1e-6
    for role in ("walk", "walk_back", "turn_left", "turn_right"):
        assert skate(role).mean < 0.12, role


@needs_mocap
def test_raw_mocap_skates_about_19_cm_per_s():
    speed, count, walks = 0.0, 0, []
    for f in mocap_files():
        c = bvh.load(f).to_metres_y_up()
        lc = make_clip(f.stem, f, c)
        s = foot_skate(c.global_positions(), c.frame_time, lc.ann.feet, lc.ann.body_height,
                       lc.ann.ground)
        speed, count = speed + s.mean * sum(s.frames), count + sum(s.frames)
        if "_walk_" in f.name:
            walks.append(s.mean)
    assert count > 5000
    assert 0.12 < speed / count < 0.26               # the issue: about 19 cm/s
    assert 0.10 < np.median(walks) < 0.20


def yaw_rotate(v, yaw):
    """Rotate (..., 3) vectors by yaw about +Y (yaw 0 keeps +Z, pi/2 takes +Z to +X)."""
    s, c = np.sin(yaw), np.cos(yaw)
    return np.stack([c * v[..., 0] + s * v[..., 2], v[..., 1], c * v[..., 2] - s * v[..., 0]],
                    axis=-1)


def root_aligned(lc):
    """Joints relative to the motion root (ground point, facing), and the root's per-frame
    ground step (in its own frame) and yaw step."""
    local = yaw_rotate(lc.clip.global_positions() - lc.traj_pos[:, None],
                       -lc.traj_yaw[:, None])
    step = yaw_rotate(np.diff(lc.traj_pos, axis=0), -lc.traj_yaw[:-1])
    return local, step, np.diff(lc.traj_yaw)


def naive_crossfade(a, b, start_a, start_b, n, pad):
    """World joints of clip a (from frame start_a - pad) crossfading linearly into clip b
    (frame start_b on) over n frames, joint positions and root steps blended in the
    root-aligned frame with no phase sync; and the (T,) mask of the blend window."""
    (la, sa, ya), (lb, sb, yb) = root_aligned(a), root_aligned(b)
    T = n + 2 * pad
    w = np.clip((np.arange(T) - pad) / n, 0.0, 1.0)
    ia, ib = start_a - pad + np.arange(T), start_b - pad + np.arange(T)
    local = (1 - w)[:, None, None] * la[ia] + w[:, None, None] * lb[ib]
    step = (1 - w)[:, None] * sa[ia] + w[:, None] * sb[ib]
    turn = (1 - w) * ya[ia] + w * yb[ib]
    yaw = np.concatenate([[0.0], np.cumsum(turn[:-1])])
    root = np.concatenate([np.zeros((1, 3)), np.cumsum(yaw_rotate(step[:-1], yaw[:-1]), 0)])
    return root[:, None] + yaw_rotate(local, yaw[:, None]), (w > 0) & (w < 1)


@needs_mocap
def test_naive_crossfade_skates_far_more_inside_its_window(walk_file, run_file):
    walk, run = (make_clip(f.stem, f, bvh.load(f).to_metres_y_up()) for f in (walk_file, run_file))
    dt = walk.clip.frame_time
    height, ground = 0.5 * (walk.ann.body_height + run.ann.body_height), walk.ann.ground
    n, pad = int(round(0.5 / dt)), 15
    inside, count = 0.0, 0
    for start_a in range(60, 180, 10):          # every phase pairing, no sync
        for start_b in (15, 20, 25, 30, 35):
            world, window = naive_crossfade(walk, run, start_a, start_b, n, pad)
            s = foot_skate(world, dt, walk.ann.feet, height, ground, frames=window)
            inside, count = inside + np.nansum([s.left * s.frames[0], s.right * s.frames[1]]), \
                count + sum(s.frames)
            if start_a == 60:   # before the window: the walk itself, moved rigidly
                src = walk.clip.global_positions()[start_a - pad:start_a - pad + len(world)]
                own = foot_skate(src, dt, walk.ann.feet, height, ground)
                assert np.allclose(s.speed[:pad - 1], own.speed[:pad - 1], atol=1e-9)
    assert count > 200
    raw_walk = foot_skate(walk.clip.global_positions(), dt, walk.ann.feet,
                          walk.ann.body_height, walk.ann.ground).mean
    assert inside / count > 0.45 and inside / count > 3 * raw_walk


def test_trace_report_splits_a_simulated_trace_at_its_blends(builtin):
    from locomotion import Controller
    from locomotion.analysis.skate import trace_report
    from locomotion.control import scripts, simulate as sim
    tr = sim.run(Controller(builtin, hz=60), *sim.parse_script(
        scripts.transition_stress_script(8, 0)))
    r = trace_report(tr, library_ground(builtin))
    assert r["steps"] == 480 and r["ground_m"] == pytest.approx(0.025, abs=1e-6)
    whole, inside, outside = r["skate"], r["skate_in_blends"], r["skate_outside_blends"]
    assert [a + b for a, b in zip(inside["frames"], outside["frames"])] == whole["frames"]
    assert sum(inside["frames"]) > 0 and sum(outside["frames"]) > 0
    lo, hi = sorted([inside["mean"], outside["mean"]])
    assert lo <= whole["mean"] <= hi
    assert sum(r["in_contact"]["frames"]) <= int(tr["contacts"].sum())
