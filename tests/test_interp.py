"""Synchronised interpolation on real mocap and the built-in clips: speed, key-time sync,
continuity under changing weights, reproduction at weight 1, batching, blend spaces."""
import numpy as np
import pytest

from locomotion.blend.interp import BlendSet
from locomotion.errors import LocomotionError
from locomotion.kernels.fk import fk_into
from locomotion.model import Clip
from conftest import mocap_files

WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0)


def load(*names):
    from locomotion.io import bvh
    from locomotion.library import make_clip
    files = [mocap_files(f"dataset-2_{n}.bvh") for n in names]
    if not all(files):
        pytest.skip("../shared/mocap is absent")
    return [make_clip(n, f[0], bvh.load(f[0]).to_metres_y_up()) for n, f in zip(names, files)]


@pytest.fixture(scope="module")
def mocap():
    return dict(zip(["walk", "run", "walk2"], load("walk_normal_001", "run_normal_001", "walk_active_001")))


@pytest.fixture(scope="module")
def builtin():
    from locomotion.library import ClipLibrary
    try:
        lib = ClipLibrary.builtin()
    except LocomotionError as e:
        pytest.skip(f"built-in clips unavailable: {e.what}")
    clips = {r: lib.by_role(r) for r in ("idle", "walk", "run")}
    if any(c is None or (r != "idle" and len(c.ann.key_times) == 0) for r, c in clips.items()):
        pytest.skip("built-in clips lack idle/walk/run with key times: "
                    + ", ".join(f"{r}={c and len(c.ann.key_times)}" for r, c in clips.items()))
    return clips


def play(bs, weights, duration, hz):
    """Play one character; weights is (K,) or a function of time. Returns per-step arrays."""
    dt = 1.0 / hz
    wf = weights if callable(weights) else (lambda t: weights)
    s = bs.new_state(1, wf(0.0))
    out = {k: [] for k in ("root", "yaw", "rot", "pos", "contacts", "phase")}
    for i in range(int(round(duration * hz))):
        for k, v in (("root", s.root_pos), ("yaw", s.root_yaw), ("rot", s.rot), ("pos", s.pos),
                     ("contacts", s.contacts), ("phase", s.phase)):
            out[k].append(v[0].copy())
        bs.step(s, wf((i + 1) * dt), dt)
    out = {k: np.array(v) for k, v in out.items()}
    J = bs.skeleton.num_joints
    rot_ws, pos_ws = np.empty((len(out["rot"]), J, 4)), np.empty((len(out["rot"]), J, 3))
    fk_into(rot_ws, pos_ws, out["rot"], out["pos"], bs.skeleton.parents)
    out["joints"] = pos_ws
    return out


def cycle_speed(lc, span):
    """The clip's own speed over its cycle: ground path length / duration (from its frames)."""
    dt = lc.clip.frame_time
    steps = np.linalg.norm(np.diff(lc.traj_pos[:, [0, 2]], axis=0), axis=1)
    f = np.arange(int(round(span[0] / dt)), int(round(span[1] / dt)))
    if getattr(lc.ann, "loop", False):  # a loop's cycle may cross its seam: steps repeat
        f = f % len(steps)
    return steps[f].sum() / (span[1] - span[0])


def path_speed(root, duration):
    return np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=1).sum() / duration


def downs(contacts):
    """Frames where each foot (left, right) touches down."""
    c = contacts.astype(int)
    return [np.nonzero(np.diff(c[:, f]) == 1)[0] + 1 for f in (0, 1)]


def check_speed_and_sync(clips, hz):
    bs = BlendSet.from_library(clips)
    speeds = []
    for w in WEIGHTS:
        weights = np.array([1 - w, w])
        knots = bs.knot_times(weights)
        period = knots[-1]
        dur = 5 * period  # whole cycles, so the average is not biased by a partial one
        run = play(bs, weights, dur, hz)
        speeds.append(path_speed(run["root"], (len(run["root"]) - 1) / hz))
        # the feet plant where the blended key times say (posture-detected, clip 0's thresholds)
        from locomotion.analysis import annotate
        blend = Clip(bs.skeleton, run["rot"], run["pos"], 1.0 / hz, "blend")
        detected = downs(annotate(blend).contacts)
        M = len(knots) - 1
        for foot in (0, 1):  # left, right: touch-down phase of clip 0 (all clips share it)
            u = np.mod(bs.stance[0, foot, 0], M)
            expect = np.interp(u, np.arange(M + 1), knots) + period * np.arange(6)
            gaps = [np.abs(expect - f / hz).min() * hz for f in detected[foot]]
            assert len(gaps) >= 3 and max(gaps) <= 2.0, (w, foot, gaps)
            # the trace's own contacts touch down at the same times
            own = [np.abs(expect - f / hz).min() * hz for f in downs(run["contacts"])[foot]]
            assert len(own) >= 3 and max(own) <= 1.0 + 1e-9, (w, foot, own)
        frames = np.concatenate(detected)
        foot_of = np.concatenate([np.zeros(len(detected[0])), np.ones(len(detected[1]))])
        order = foot_of[np.argsort(frames, kind="stable")]
        assert (np.diff(order) != 0).all(), "feet must alternate"
    speeds = np.array(speeds)
    assert (np.diff(speeds) > 0).all(), speeds
    for k, i in ((0, 0), (1, -1)):
        own = cycle_speed(clips[k], bs.cycles[k].span)
        assert abs(speeds[i] - own) < 0.02 * own, (speeds[i], own)
    return speeds


def test_walk_run_speed_and_sync_mocap(mocap):
    check_speed_and_sync([mocap["walk"], mocap["run"]], hz=30)


def test_walk_walk_all_key_times_sync_mocap(mocap):
    """Two walks share the event order, so all four events are knots (M = 4)."""
    bs = BlendSet.from_library([mocap["walk"], mocap["walk2"]])
    assert bs.knot_t.shape[1] == 5
    check_speed_and_sync([mocap["walk"], mocap["walk2"]], hz=30)


def test_walk_run_speed_and_sync_builtin(builtin):
    check_speed_and_sync([builtin["walk"], builtin["run"]], hz=60)


def test_changing_weights_keep_the_root_continuous(mocap):
    clips = [mocap["walk"], mocap["run"], mocap["walk2"]]
    bs = BlendSet.from_library(clips)
    rng = np.random.default_rng(11)
    table = rng.uniform(0.0, 1.0, size=(21, 3))
    table[::4] = (1, 0, 0)
    table[2::4] = (0, 1, 0)  # full swings walk <-> run
    hz = 60
    run = play(bs, lambda t: table[min(int(t / 0.5), 20)], 10.0, hz)
    fastest = max(cycle_speed(c, cy.span) for c, cy in zip(clips, bs.cycles))
    steps = np.linalg.norm(np.diff(run["root"], axis=0), axis=1)
    assert steps.max() <= 1.5 * fastest / hz
    hips = run["joints"][:, bs.body_root]
    assert np.abs(np.diff(hips, axis=0)).max() <= 1.5 * fastest / hz + 0.01  # no pop
    assert np.isfinite(run["joints"]).all()
    assert np.abs(run["root"][:, 1]).max() == 0.0  # the ground root stays on the floor


def facing_local(p, origin, yaw):
    """Points (J, 3) relative to a ground origin, in the facing frame (left, up, forward)."""
    d, c, s = p - origin, np.cos(yaw), np.sin(yaw)
    return np.stack([d[:, 0] * c - d[:, 2] * s, d[:, 1], d[:, 0] * s + d[:, 2] * c], -1)


def test_weight_one_reproduces_the_clip(mocap):
    """Alone, a clip plays back as itself: joints relative to its ground root and facing
    equal the clip's own frames (checked where the seam correction is still ~0)."""
    bs = BlendSet.from_library([mocap["walk"], mocap["run"]])
    lc, cy = mocap["run"], bs.cycles[1]
    dt = lc.clip.frame_time
    s = bs.new_state(1, [0.0, 1.0])
    world = lc.clip.global_positions()
    b, errors = bs.body_root, []
    for _ in range(int(round(cy.period / dt))):
        bs.step(s, [0.0, 1.0], dt)
        t = s.times[0, 1]
        if (t - cy.span[0]) / cy.period > 0.2:
            continue
        f = int(round(t / dt))
        assert abs(f * dt - t) < 1e-6  # stepping at the clip's rate lands on its frames
        _, pos_ws = (np.empty((1, len(s.rot[0]), 4)), np.empty((1, len(s.rot[0]), 3)))
        fk_into(_, pos_ws, s.rot, s.pos, bs.skeleton.parents)
        want = facing_local(world[f, b:], lc.traj_pos[f] + (0, lc.ann.ground, 0), lc.traj_yaw[f])
        got = facing_local(pos_ws[0, b:], s.root_pos[0], s.root_yaw[0])
        errors.append(((t - cy.span[0]) / cy.period, np.abs(want - got).max()))
    # the cycle's own pose gap between its end and its start, which closing the seam spreads
    # linearly over the cycle (0 at the start, all of it at the end)
    f0, f1 = (int(round(x / dt)) for x in cy.span)
    gap = np.abs(facing_local(world[f1, b:], lc.traj_pos[f1], lc.traj_yaw[f1])
                 - facing_local(world[f0, b:], lc.traj_pos[f0], lc.traj_yaw[f0])).max()
    errors = np.array(errors)
    assert len(errors) >= 4 and errors[0, 0] == pytest.approx(0.0, abs=1e-9)
    assert errors[0, 1] < 1e-9  # at the cycle start: the clip's frame exactly
    assert (errors[:, 1] <= 1.2 * errors[:, 0] * gap + 1e-9).all(), (errors, gap)


def test_batch_of_characters_equals_one_by_one(mocap):
    bs = BlendSet.from_library([mocap["walk"], mocap["run"]])
    w = np.array([[1.0, 0.0], [0.3, 0.7], [0.5, 0.5]])
    batch = bs.new_state(3, w)
    singles = [bs.new_state(1, w[i:i + 1]) for i in range(3)]
    for step in range(50):
        ww = np.roll(w, step // 10, axis=0)
        bs.step(batch, ww, 1 / 60)
        for i in range(3):
            bs.step(singles[i], ww[i:i + 1], 1 / 60)
    for i in range(3):
        assert np.array_equal(batch.pos[i], singles[i].pos[0])
        assert np.array_equal(batch.rot[i], singles[i].rot[0])
        assert np.array_equal(batch.root_pos[i], singles[i].root_pos[0])


def chord_speed(root, period, hz):
    """Average speed over whole blended cycles: straight distance from one cycle's start to
    the next (what a blend space's speed means), summed, over the time."""
    idx = np.round(np.arange(0, len(root) / hz - 1e-9, period) * hz).astype(int)
    chords = np.linalg.norm(np.diff(root[idx][:, [0, 2]], axis=0), axis=1)
    return chords.sum() / ((idx[-1] - idx[0]) / hz)


def check_blend_space(clips, hz):
    bs = BlendSet.from_library(clips)
    space = bs.blend_space(("speed",))
    own = [cycle_speed(c, cy.span) for c, cy in zip(clips, bs.cycles)]
    lo, hi = min(own), max(own)
    for v in np.linspace(lo, hi, 7):
        w = space.weights(v)
        synced = (w * bs.synced).sum() > 0
        period = bs.knot_times(w)[-1] if synced else 1.0
        run = play(bs, w, 4 * period + 1.5 / hz, hz)
        got = chord_speed(run["root"], period, hz)
        assert abs(got - v) <= max(0.05 * v, 0.01), (v, got, w)


def test_blend_space_hits_target_speed_mocap(mocap):
    check_blend_space([mocap["walk"], mocap["run"], mocap["walk2"]], hz=30)


def test_blend_space_idle_walk_run_builtin(builtin):
    check_blend_space([builtin["idle"], builtin["walk"], builtin["run"]], hz=60)


def test_errors(mocap):
    import dataclasses
    walk = mocap["walk"]
    no_keys = dataclasses.replace(walk, ann=dataclasses.replace(walk.ann, key_times=np.zeros((0, 5))))
    with pytest.raises(LocomotionError, match="key times"):
        BlendSet.from_library([mocap["run"], no_keys])
    bs = BlendSet.from_library([walk, mocap["run"]])
    s = bs.new_state(1)
    for bad in ([-1.0, 1.0], [np.nan, 1.0], [[1.0, 0.0, 0.0]]):
        with pytest.raises((LocomotionError, ValueError)):
            bs.step(s, np.array(bad), 1 / 60)
    with pytest.raises(LocomotionError, match="sync"):
        BlendSet.from_library([walk, mocap["run"]], sync="all")  # walk and run order differ


def test_speed_by_turn_rate_space_mocap():
    """2D blend space (speed x turn rate) over walk, run and the two walking turns."""
    clips = load("walk_normal_001", "run_normal_001", "walk-turn-left_normal_001",
                 "walk-turn-right_normal_001")
    bs = BlendSet.from_library(clips)
    space = bs.blend_space(("speed", "turn_rate"))
    assert space.samples[2, 1] > 0.1 and space.samples[3, 1] < -0.1  # left turns left
    for target in ((1.3, 0.0), (1.15, 0.15), (1.2, -0.15), (2.0, 0.1), (2.8, 0.0)):
        w = space.weights(target)
        period = bs.knot_times(w)[-1]
        run = play(bs, w, 4 * period + 1.5 / 60, 60)
        T = (len(run["yaw"]) - 1) / 60
        speed, turn = chord_speed(run["root"], period, 60), (run["yaw"][-1] - run["yaw"][0]) / T
        assert abs(speed - target[0]) <= 0.05 * target[0], (target, speed, w)
        assert abs(turn - target[1]) <= 0.03, (target, turn, w)


def test_velocity_space_for_strafes_builtin(builtin):
    """2D velocity space (left, forward) over walk, strafes and walking back."""
    from locomotion.library import ClipLibrary
    lib = ClipLibrary.builtin()
    clips = [lib.by_role(r) for r in ("walk", "strafe_left", "strafe_right", "walk_back")]
    if any(c is None for c in clips):
        pytest.skip("built-in clips lack a strafe or walk_back")
    bs = BlendSet.from_library(clips)
    space = bs.blend_space(("velocity",))
    for target in ((0.4, 0.6), (-0.3, 0.5), (0.5, -0.3), (0.0, 1.0)):  # inside their hull
        w = space.weights(target)
        period = bs.knot_times(w)[-1]
        run = play(bs, w, 4 * period + 1.5 / 60, 60)
        idx = np.round(np.arange(0, len(run["root"]) / 60 - 1e-9, period) * 60).astype(int)
        d = (run["root"][idx[-1]] - run["root"][idx[0]]) / ((idx[-1] - idx[0]) / 60)
        assert abs(run["yaw"]).max() < 0.05  # facing stays +Z, so world x = left, z = forward
        assert np.hypot(d[0] - target[0], d[2] - target[1]) <= 0.05 * np.hypot(*target), (target, d, w)


def test_one_frame_clip_holds_its_posture(builtin):
    """A single-frame clip (an empty span) in a blend holds its only posture: no division by
    its zero duration, a finite pose, and at weight 1 for it exactly that frame's posture."""
    from locomotion.library import make_clip
    idle = builtin["idle"]
    still = make_clip("still", idle.file, idle.clip.frames(0, 1))
    bs = BlendSet.from_library([builtin["walk"], still])
    s = bs.new_state(1, [0.5, 0.5])
    for _ in range(30):
        bs.step(s, [0.5, 0.5], 1.0 / 60.0)
    assert s.times[0, 1] == 0.0 and np.isfinite(s.rot).all() and np.isfinite(s.pos).all()
    bs.step(s, [0.0, 1.0], 1.0 / 60.0)
    b = bs.body_root
    np.testing.assert_allclose(s.rot[0, b + 1:], still.clip.rotations[0, b + 1:], atol=1e-12)
