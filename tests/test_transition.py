"""Transition math: weight ramps, sync timing, gait phase, inertialization offsets; and in the
controller: overlap timing, held end poses, interrupted fades without a pop."""
import numpy as np
import pytest

from locomotion import quat
from locomotion.control.controller import Controller, Input
from locomotion.control.machine import Machine
from locomotion.control.store import ClipStore
from locomotion.kernels import pipeline as P
from locomotion.kernels import playback as KP

from control_metrics import accelerations, source_acceleration


@pytest.fixture(scope="module")
def bank(library):
    return ClipStore.of(library)


def ramp(u, curve):
    return KP.fade_weight(1.0, KP.LINEAR if curve == "linear" else KP.SMOOTH, 0.0, u)


def crossed(t0, t1, mark, wrap=None):
    ok, x = KP.crossed(t0, t1, mark, wrap is not None, *(wrap or (0.0, 0.0)))
    return x if ok else None


@pytest.mark.parametrize("curve", ["linear", "smooth"])
def test_ramps_rise_monotonically_from_0_to_1(curve):
    u = np.linspace(-0.2, 1.2, 281)
    w = np.array([ramp(x, curve) for x in u])
    assert w[0] == 0.0 and w[-1] == 1.0
    assert np.all(np.diff(w) >= 0.0)
    assert ramp(0.5, curve) == pytest.approx(0.5)
    if curve == "smooth":   # zero slope at both ends: the blend starts and ends gently
        assert ramp(0.01, curve) < 0.001 and ramp(0.99, curve) > 0.999


def test_fade_continues_from_its_start_weight():
    assert KP.fade_weight(0.4, KP.LINEAR, 0.3, 0.0) == pytest.approx(0.3)
    assert KP.fade_weight(0.4, KP.LINEAR, 0.3, 0.2) == pytest.approx(0.65)
    assert KP.fade_weight(0.4, KP.LINEAR, 0.3, 0.4) == 1.0
    assert KP.fade_weight(0.0, KP.SMOOTH, 0.0, 0.0) == 1.0


def test_crossed_reports_how_long_ago_a_mark_passed():
    assert crossed(0.9, 1.0, 0.95) == pytest.approx(0.05)
    assert crossed(0.9, 1.0, 0.9) is None          # the start instant is not a crossing
    assert crossed(0.9, 1.0, 1.0) == pytest.approx(0.0)
    # a step that wrapped from the end of the cycle to its beginning
    wrap = (0.0, 1.0)
    assert crossed(0.95, 0.02, 0.98, wrap) == pytest.approx(0.04)
    assert crossed(0.95, 0.02, 0.01, wrap) == pytest.approx(0.01)
    assert crossed(0.95, 0.02, 0.5, wrap) is None


def test_gait_phase_maps_foot_lifts_between_gaits(bank):
    walk = bank.infos[bank.index["walk"]]
    run = bank.infos[bank.index["run"]]
    r0, l0, r1 = walk.phase_keys
    assert KP.gait_phase(*walk.phase_keys, r0) == pytest.approx(0.0)
    assert KP.gait_phase(*walk.phase_keys, l0) == pytest.approx(0.5)
    # a left lift in the walk enters the run at its left lift
    assert KP.time_at_phase(*run.phase_keys, KP.gait_phase(*walk.phase_keys, l0)) == \
        pytest.approx(run.phase_keys[1])
    for t in np.linspace(r0, r1 - 1e-6, 17):
        assert KP.time_at_phase(*walk.phase_keys, KP.gait_phase(*walk.phase_keys, t)) == \
            pytest.approx(t)
    idle = bank.infos[bank.index["idle"]]
    assert idle.phase_keys is None and bank.table[idle.index, KP.C_HAS_PHASE] == 0.0
    assert bank.table[walk.index, KP.C_R0:KP.C_R1 + 1].tolist() == list(walk.phase_keys)


def test_a_clip_without_strides_enters_the_next_at_its_begin(library):
    """Idle has no gait phase: the walk (sync none) starts at its begin, late by at most the
    step in which the request fell."""
    ctrl = Controller(library)
    walk = ctrl.store.infos[ctrl.store.index["walk"]]
    ctrl.step(Input((0, 1)))
    if ctrl.store.by_role("start_walk") is not None:     # the start, inertialized (issue 15)
        (b, tb, _), = ctrl.active_clips
        assert b == "start_walk"
        walk = ctrl.store.infos[ctrl.store.index["start_walk"]]
    else:
        (a, _, _), (b, tb, _) = ctrl.active_clips
        assert (a, b) == ("idle", "walk")
    assert walk.blend["begin"] <= tb <= walk.blend["begin"] + ctrl.dt + 1e-12


def test_overlap_window_comes_from_the_blend_windows(bank):
    walk = bank.infos[bank.index["walk"]]
    run = bank.infos[bank.index["run"]]
    a = walk.blend["end"] - walk.blend["blend_begin"]
    b = run.blend["blend_end"] - run.blend["begin"]
    assert KP.window_duration(walk.index, run.index, bank.table) == pytest.approx(min(a, b))


def _poses(rng, n=1, J=5):
    rot = quat.normalize(rng.normal(size=(n, J, 4)))
    return np.ascontiguousarray(rot), rng.normal(size=(n, J, 3))


def test_inertialization_starts_at_what_was_shown_and_decays_to_the_new_motion():
    rng = np.random.default_rng(4)
    J, dt, h = 5, 1e-4, np.array([0.1])   # a tiny step: the first-order terms dominate
    src, dst = _poses(rng, 1, J), _poses(rng, 1, J)
    v_src, v_dst = rng.normal(size=(1, J, 3)), rng.normal(size=(1, J, 3))
    src_prev = (src[0], src[1] - v_src * dt)
    dst_next = (dst[0], dst[1] + v_dst * dt)
    offs = [np.zeros((1, J, 3)) for _ in range(4)]
    P.inertialize_record_into(*offs, src[0], src[1], src_prev[0], src_prev[1], dst[0], dst[1],
                              dst_next[0], dst_next[1], np.arange(1), dt)
    out_rot, out_pos = np.empty((1, J, 4)), np.empty((1, J, 3))
    saved = [o.copy() for o in offs]
    P.inertialize_apply_into(out_rot, out_pos, *offs, dst[0], dst[1], h, 0.0)
    same = np.abs(np.abs((out_rot * src[0]).sum(-1)) - 1.0).max()
    assert same < 1e-12 and np.allclose(out_pos, src[1])
    # velocity carries over: one step on, the shown motion continues at the shown velocity
    for o, k in zip(offs, saved):
        o[:] = k
    P.inertialize_apply_into(out_rot, out_pos, *offs, dst_next[0], dst_next[1], h, dt)
    assert np.abs(out_pos - (src[1] + v_src * dt)).max() < 1e-5   # v dt is ~2e-4
    # after many halflives only the new motion is left
    P.inertialize_apply_into(out_rot, out_pos, *offs, dst[0], dst[1], h, 5.0)
    assert np.allclose(out_pos, dst[1], atol=1e-9)
    assert np.abs(np.abs((out_rot * dst[0]).sum(-1)) - 1.0).max() < 1e-9
    # no switching rows: nothing is recorded
    before = [o.copy() for o in offs]
    P.inertialize_record_into(*offs, dst[0], dst[1], dst[0], dst[1], src[0], src[1],
                              src[0], src[1], np.zeros(0, np.int64), dt)
    assert all(np.array_equal(a, b) for a, b in zip(before, offs))


def _run(ctrl, schedule, seconds):
    """Step with the input from `schedule(t)`; world positions and active clips per step."""
    pos, clips = [], []
    for k in range(int(round(seconds * ctrl.hz))):
        ctrl.step(schedule(k * ctrl.dt))
        pos.append(ctrl.pose.positions.copy())
        clips.append(ctrl.active_clips)
    return np.array(pos), clips


def test_overlap_window_sync_starts_the_next_clip_at_the_previous_blend_begin(library):
    m = Machine.default()
    ctrl = Controller(library, machine=m)
    ctrl.queue("run")
    _, clips = _run(ctrl, lambda t: Input(), 6.0)
    # leave idle at its blend_begin, the queued run enters at its begin
    idle = ctrl.store.infos[ctrl.store.index["idle"]]
    k = next(i for i, c in enumerate(clips) if len(c) == 2)
    (a, ta, _), (b, tb, wb) = clips[k]
    assert (a, b) == ("idle", "run")
    # the start is found at the step after the crossing, then that step runs: within 2 dt
    late = ta - idle.blend["blend_begin"]
    assert 0.0 < late <= 2 * ctrl.dt + 1e-9
    run = ctrl.store.infos[ctrl.store.index["run"]]
    assert tb == pytest.approx(run.blend["begin"] + late, abs=1e-9)


def test_endpose_holds_the_previous_posture(library):
    ctrl = Controller(library, transition="endpose")
    _, clips = _run(ctrl, lambda t: Input((0, 1)) if t < 2.0 else Input((0, 1), run=True), 2.6)
    fades = [c for c in clips if len(c) == 2 and c[0][0] == "walk" and c[1][0] == "run"]
    assert len(fades) > 5
    assert len({c[0][1] for c in fades}) == 1          # the walk's time stands still
    assert np.all(np.diff([c[1][2] for c in fades]) > 0)  # while the run's weight rises


@pytest.mark.parametrize("mode", ["overlap", "endpose", "inertialize"])
def test_interrupted_transitions_do_not_pop(library, mode):
    ctrl = Controller(library, transition=mode)
    dt = ctrl.dt

    def schedule(t):   # walk, run, back to walk mid-blend, then a stop mid-blend
        if t < 2.0:
            return Input((0, 1))
        if t < 2.1:
            return Input((0, 1), run=True)
        if t < 2.2:
            return Input((0, 1))
        return Input() if t > 2.25 else Input((0, 1), run=True)
    pos, clips = _run(ctrl, schedule, 4.0)
    assert np.isfinite(pos).all()
    assert any(len(c) == 2 for c in clips[int(2.0 / dt):int(2.3 / dt)]) or mode == "inertialize"
    # a pop would be a spike far above anything the clips themselves do
    acc = accelerations(pos, dt)
    span = slice(int(1.95 / dt), int(3.5 / dt))
    assert acc[span].max() <= 1.5 * source_acceleration(library, ["walk", "run", "idle"], ctrl.hz)
