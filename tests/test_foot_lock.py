"""Issue 5 foot locking: the controller's stage 11 (on by default) on the transition-stress
script (built-in clips and mocap), and the FootLock job on hand-made poses (landing, pin,
release, pelvis drop, pivot under a turning body, validation)."""
import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, quat
from locomotion.analysis import motion_quality as MQ
from locomotion.analysis import skate as SK
from locomotion.control import simulate as sim
from locomotion.control.scripts import transition_stress_script
from locomotion.ik.foot_lock import FootLock
from locomotion.kernels import foot_lock as K
from locomotion.control.state import CrowdState
from locomotion.kernels.fk import fk_into

from control_metrics import accelerations, source_acceleration, transition_frames

HZ = 60
SCRIPT_S = 24.0


def _run(library, footlock, seconds=SCRIPT_S, seed=0):
    duration, events = sim.parse_script(transition_stress_script(seconds, seed))
    ctrl = Controller(library, hz=HZ, footlock=footlock)
    return sim.run(ctrl, duration, events), ctrl


@pytest.fixture(scope="module", params=["builtin", "mocap"])
def runs(request):
    if request.param == "builtin":
        lib = ClipLibrary.builtin()
    else:
        lib = ClipLibrary.load(request.getfixturevalue("mocap_dir"))
    on, ctrl = _run(lib, True)
    off, _ = _run(lib, False)
    return request.param, lib, ctrl, on, off


def _skate(lib, trace):
    return SK.trace_skate(trace, SK.library_ground(lib)).mean


def test_skate_on_the_stress_script(runs):
    _, lib, _, on, off = runs
    s_on, s_off = _skate(lib, on), _skate(lib, off)
    assert s_on <= 0.15
    assert s_on <= 0.5 * s_off


def test_no_footlock_flag_skips_the_stage(runs):
    _, lib, _, _, off = runs
    ctrl = Controller(lib, hz=HZ, footlock=False)   # nothing attached at all
    duration, events = sim.parse_script(transition_stress_script(SCRIPT_S, 0))
    assert np.array_equal(sim.run(ctrl, duration, events)["joints"], off["joints"])


def test_simulate_locks_feet_unless_told_not_to(tmp_path):
    """`python -m locomotion simulate` runs foot locking by default; --no-footlock turns it
    off (the trace's contacts are then the clips' labels, and its feet slide)."""
    import json

    from locomotion.cli import main
    script = tmp_path / "s.json"
    script.write_text(json.dumps(transition_stress_script(6.0, 2)))
    traces = {}
    for flags in ((), ("--no-footlock",)):
        out = tmp_path / f"t{len(flags)}.npz"
        assert main(["simulate", "--script", str(script), "--out", str(out), *flags]) == 0
        traces[flags] = dict(np.load(out))
    on, off = traces[()], traces[("--no-footlock",)]
    assert SK.trace_contact_speed(on).mean < 0.01 < SK.trace_contact_speed(off).mean
    ground = SK.library_ground(ClipLibrary.builtin())
    assert SK.trace_skate(on, ground).mean < 0.5 * SK.trace_skate(off, ground).mean


def test_skate_is_lower_with_locking(runs):
    _, lib, _, on, off = runs
    assert _skate(lib, on) < 0.85 * _skate(lib, off)


def test_reported_contact_is_still(runs):
    assert SK.trace_contact_speed(runs[3]).mean < 0.01


def test_reported_contact_is_much_stiller_with_locking(runs):
    _, _, _, on, off = runs
    assert SK.trace_contact_speed(on).mean < 0.5 * SK.trace_contact_speed(off).mean


def test_no_new_pops(runs):
    name, lib, ctrl, on, _ = runs
    during = transition_frames(on, HZ)[1:-1]
    names = [n for n in ctrl.store.roles.values() if n in lib.clips]
    assert accelerations(on["joints"], 1 / HZ)[during].max() <= 1.5 * source_acceleration(lib, names, HZ)


def _knee_forward(trace, legs):
    """(T, L) bend angle (rad) and whether each knee points ahead of its hip-ankle line
    (along the facing): a hyper-extended or flipped knee points backwards."""
    X, yaw = trace["joints"], trace["root_yaw"]
    facing = np.stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)], axis=-1)
    bend, ahead = [], []
    for g in legs:
        thigh, shin = X[:, g.knee] - X[:, g.hip], X[:, g.ankle] - X[:, g.knee]
        c = np.linalg.norm(np.cross(thigh, shin), axis=-1)
        bend.append(np.arctan2(c, np.einsum("ij,ij->i", thigh, shin)))
        off = X[:, g.knee] - 0.5 * (X[:, g.hip] + X[:, g.ankle])
        ahead.append(np.einsum("ij,ij->i", off, facing) > 0)
    return np.array(bend).T, np.array(ahead).T


def test_knees_never_hyperextend_or_flip(runs):
    _, _, ctrl, on, off = runs
    bend_on, ahead_on = _knee_forward(on, ctrl.foot_lock.legs)
    bend_off, ahead_off = _knee_forward(off, ctrl.foot_lock.legs)
    assert np.isfinite(bend_on).all()
    # wherever the animation bends a knee forward, the corrected knee bends forward too
    flipped = (bend_on > np.radians(5)) & ~ahead_on & (bend_off > np.radians(5)) & ahead_off
    assert flipped.sum() == 0
    # and by the motion-quality measure: never bent backward, no pole flip between frames
    report = MQ.knees(on["joints"], [(g.hip, g.knee, g.ankle) for g in ctrl.foot_lock.legs],
                      on["root_yaw"]).report()
    assert report["ok"] and report["backward_frames"] == 0, report


def test_reported_contacts_are_the_locked_feet(runs):
    _, lib, _, on, off = runs
    # with locking on, a foot reported down is a locked one: held within 1 mm per step
    for f, (ankle, toe) in enumerate(SK.trace_feet(on)):
        both = on["contacts"][1:, f] & on["contacts"][:-1, f]
        step = np.linalg.norm(np.diff(on["joints"][:, [ankle, toe]], axis=0), axis=-1).min(-1)
        assert both.sum() > 200 and np.percentile(step[both], 95) < 1e-3
    # with it off the controller reports the clips' labels, which slide
    assert SK.trace_contact_speed(off).mean > 0.05


def test_feet_stay_above_their_resting_heights(runs):
    _, _, ctrl, on, _ = runs
    lock = ctrl.foot_lock
    for g, toe, (ra, rt) in zip(lock.legs, lock.toes, lock.rest):
        assert on["joints"][:, g.ankle, 1].min() >= ra - 1e-6
        assert on["joints"][:, toe, 1].min() >= rt - 1e-6


def test_locked_pin_point_holds_horizontally():
    lib = ClipLibrary.builtin()
    duration, events = sim.parse_script(transition_stress_script(8.0, 1))
    ctrl = Controller(lib, hz=HZ)
    lock = ctrl.foot_lock
    held, prev = [], None
    k_event, inp = 0, None
    for k in range(int(duration * HZ)):
        while k_event < len(events) and events[k_event][0] <= k / HZ + 1e-9:
            inp = events[k_event][1]
            k_event += 1
        ctrl.step(inp)
        pins = [lock.leg_joints[f, 2] if lock.pin_point[0, f] == 0 else lock.toes[f] for f in (0, 1)]
        now = (lock.locked[0].copy(), lock.reached[0].copy(), pins,
               ctrl.pose.positions[pins])
        if prev is not None:
            for f in (0, 1):
                if prev[0][f] and now[0][f] and now[1][f] and prev[2][f] == now[2][f]:
                    held.append(np.hypot(*(now[3][f] - prev[3][f])[[0, 2]]))
        prev = now
    assert len(held) > 200
    assert max(held) < 1e-3   # IK exact to 1 nm; the toe follows the kept foot rotation


def test_identical_reruns_and_reset():
    lib = ClipLibrary.builtin()
    a, ctrl = _run(lib, True, seconds=6.0, seed=3)
    b, _ = _run(lib, True, seconds=6.0, seed=3)
    assert np.array_equal(a["joints"], b["joints"])
    ctrl.reset()   # new buffers: the lock state starts over with them
    duration, events = sim.parse_script(transition_stress_script(6.0, 3))
    c = sim.run(ctrl, duration, events)
    assert np.array_equal(a["joints"], c["joints"])


# ---------------------------------------------------------------- the job on hand-made poses
@pytest.fixture(scope="module")
def stance():
    """The built-in walk's double-support frame (both feet down), as one posed character."""
    lib = ClipLibrary.builtin()
    walk = lib.by_role("walk")
    f = int(np.nonzero(walk.ann.contacts.all(axis=1))[0][0])
    rot = walk.clip.rotations[f:f + 1].copy()
    pos = walk.clip.translations[f:f + 1].copy()
    return lib, rot, pos


def _posed(rot, pos, parents):
    R, X = np.empty_like(rot), np.empty_like(pos)
    fk_into(R, X, rot, pos, parents)
    return R, X


def _slide(lock, rot0, pos0, joint, offsets, contacts):
    """Run the job over the stance with `joint`'s local translation moved by offsets[k] (z)
    at step k; the ankles' output positions (T, 2, 3) and the animated ones."""
    out, anim = [], []
    ankles = lock.leg_joints[:, 2]
    for dz, c in zip(offsets, contacts):
        rot, pos = rot0.copy(), pos0.copy()
        pos[0, joint, 2] += dz
        R, X = _posed(rot, pos, lock.parents)
        anim.append(X[0, ankles].copy())
        lock.run(rot, pos, R, X, c, 1 / HZ)
        out.append(X[0, ankles].copy())
    return np.array(out), np.array(anim), (rot, pos, R, X)


def test_pelvis_drops_when_a_planted_leg_would_overstretch(stance):
    lib, rot0, pos0 = stance
    lock = FootLock.from_library(lib)
    # still for 1/6 s (the feet land and lock), then the animation slides the body 9 cm
    # forward over a second
    offsets = [0.0] * 10 + [0.0015 * k for k in range(1, 61)]
    path, _, (rot, pos, R, X) = _slide(lock, rot0, pos0, lock.body, offsets, [(True, True)] * 70)
    assert lock.locked.all()
    assert 0.01 < lock.drop[0] <= lock.max_drop
    assert np.abs(path[10:] - path[10])[..., [0, 2]].max() < 0.005
    R2, X2 = _posed(rot, pos, lock.parents)   # local and world outputs agree
    assert np.abs(X2 - X).max() < 1e-9


def test_landing_comes_to_rest_and_release_returns_smoothly(stance):
    lib, rot0, pos0 = stance
    lock = FootLock.from_library(lib)
    # the animation slides forward 1 cm per step; the left contact starts at step 5 and
    # ends at step 22
    offsets = [0.01 * k for k in range(70)]
    contacts = [(5 <= k < 22, True) for k in range(70)]
    locked = []
    orig = lock.run

    def run(*a, **kw):
        out = orig(*a, **kw)
        locked.append(bool(out[0, 0]))
        return out
    lock.run = run
    path, anim, _ = _slide(lock, rot0, pos0, 0, offsets, contacts)
    path, anim, locked = path[:, 0], anim[:, 0], np.array(locked)
    assert not locked[:5].any() and locked[5 + round(K.LAND_S * HZ)]   # lands, then locks
    held = np.nonzero(locked)[0]
    assert np.ptp(path[held][:, [0, 2]], axis=0).max() < 1e-6      # still while locked
    assert not locked[22:].any()                                     # released at the end
    assert np.linalg.norm(path[-1] - anim[-1]) < 0.02               # back on the animation
    step = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert step.max() < 0.04                                         # no jump
    assert np.abs(np.diff(step)).max() < 0.01                        # nor a kick in speed
    assert path[22:, 1].max() > anim[22:, 1].max() + 0.01           # it steps, not slides


def test_planted_feet_pivot_under_a_body_turning_on_the_spot(stance):
    """The steering turns the body about its motion root at 180 deg/s (a root-yaw
    correction) over the planted left foot: with the pivot the body turns about that foot,
    whose correction (how far the animation carried it off) stays small; the motion root
    does not move."""
    lib, rot0, pos0 = stance
    R0, X0 = _posed(rot0, pos0, lib.skeleton.parents)
    root = X0[0, 0] * [1.0, 0.0, 1.0]
    corr = {}
    for pivot in (0.0, 1.0):
        lock = FootLock.from_library(lib, pivot=pivot)
        b = CrowdState(1, lib.skeleton.num_joints)
        b.root_pos[0] = root
        rate = np.pi / HZ
        for k in range(16):   # a quarter second: 45 degrees
            turn = quat.from_yaw(k * rate)
            b.local_rot[0] = rot0[0]
            b.local_pos[0] = pos0[0]
            b.local_rot[0, 0] = quat.mul(turn, rot0[0, 0])
            b.local_pos[0, 0] = root + quat.rotate(turn, pos0[0, 0] - root)
            b.heading_step[0], b.delta[0] = (rate if k else np.nan), 0.0
            np.copyto(b.prev_world_pos, b.world_pos)
            fk_into(b.world_rot, b.world_pos, b.local_rot, b.local_pos, lock.parents)
            lock(b, (True, False), 1 / HZ)
        assert lock.locked[0, 0] or pivot == 0.0
        corr[pivot] = np.hypot(lock.corr[0, 0, 0], lock.corr[0, 0, 2])
        assert np.array_equal(b.root_pos[0], root)
    assert corr[1.0] < 0.5 * corr[0.0]


def test_validation(stance):
    lib, rot, pos = stance
    lock = FootLock.from_library(lib)
    with pytest.raises(ValueError, match="two legs"):
        FootLock(lib.skeleton, lock.legs[:1], lock.toes[:1], lock.rest, 1.7)
    for bad in ({"height": 0.0}, {"radius": -1.0}, {"max_drop": -0.1}, {"soften": 0.0},
                {"halflife": float("nan")}, {"pivot": 1.5}, {"step_max": -1.0}, {"near": 0.0}):
        kw = dict(height=1.7) | bad
        with pytest.raises(ValueError):
            FootLock(lib.skeleton, lock.legs, lock.toes, lock.rest, **kw)
    with pytest.raises(ValueError, match="not a child"):
        FootLock(lib.skeleton, lock.legs, [lock.toes[1], lock.toes[0]], lock.rest, 1.7)
    R, X = _posed(rot, pos, lock.parents)
    with pytest.raises(ValueError, match="pos_ws"):
        lock.run(rot, pos, R, X[:, :-1].copy(), (True, True), 1 / HZ)
    with pytest.raises(ValueError, match="rot_ls"):
        lock.run(rot.astype(np.float32), pos, R, X, (True, True), 1 / HZ)
    with pytest.raises(ValueError, match="contacts"):
        lock.run(rot, pos, R, X, (True, True, False), 1 / HZ)
    with pytest.raises(ValueError, match="dt"):
        lock.run(rot, pos, R, X, (True, True), 0.0)


# ---------------------------------------------------------------- a batch of characters
def test_warm_up_for_a_batch():
    lock = FootLock.from_library(ClipLibrary.builtin(), num_characters=64)
    lock.warm_up(parallel=True)
    assert not lock.primed.any() and not lock.corr.any()


@pytest.mark.parametrize("parallel", [False, True])
def test_a_batch_locks_each_character_as_alone(parallel):
    """64 characters, each on its own clip and phase, turning, in one batch (serial or
    `_par` kernels) give what 64 single-character jobs give, to the bit."""
    lib = ClipLibrary.builtin()
    clips = list(lib.clips.values())
    n, rng = 64, np.random.default_rng(11)
    which, start = rng.integers(0, len(clips), n), rng.integers(0, 40, n)
    turn = rng.normal(0.0, 0.02, n)
    batch, lock = CrowdState(n, lib.skeleton.num_joints), FootLock.from_library(lib, n)
    alone = [(CrowdState(1, lib.skeleton.num_joints), FootLock.from_library(lib)) for _ in range(n)]
    for k in range(40):
        contacts = np.zeros((n, 2), np.bool_)
        for i in range(n):
            lc = clips[which[i]]
            f = (start[i] + k) % lc.clip.num_frames
            batch.local_rot[i], batch.local_pos[i] = lc.clip.rotations[f], lc.clip.translations[f]
            contacts[i] = lc.ann.contacts[f]
        batch.heading_step[:] = turn if k else np.nan
        np.copyto(batch.prev_world_pos, batch.world_pos)
        fk_into(batch.world_rot, batch.world_pos, batch.local_rot, batch.local_pos, lock.parents)
        for i, (b, one) in enumerate(alone):
            for name in ("local_rot", "local_pos", "world_rot", "world_pos", "prev_world_pos",
                         "heading_step"):
                getattr(b, name)[0] = getattr(batch, name)[i]
            one(b, contacts[i], 1 / HZ)
        lock(batch, contacts, 1 / HZ, parallel=parallel)
        for i, (b, one) in enumerate(alone):
            assert batch.world_pos[i].tobytes() == b.world_pos[0].tobytes(), (k, i)
            assert batch.local_rot[i].tobytes() == b.local_rot[0].tobytes(), (k, i)
            assert lock.corr[i].tobytes() == one.corr[0].tobytes(), (k, i)
    assert lock.locked.any() and lock.body_off.any()
