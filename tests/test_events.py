"""Issue 13 events: on/off checked at registration; clip_end, transition and notify (from a
clip sidecar's "notifies") at the right step and clip time, in a crossfade and in a blend
space; listeners that raise; the same through a Crowd of 16 (index first)."""
import json
import math
import shutil

import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, Crowd, Input
from locomotion.analysis import sidecar
from locomotion.control.machine import BLEND_PATH, MODES
from locomotion.errors import LocomotionError

from conftest import ASSETS
from test_crowd import random_inputs

N = 16
NOTIFIES = [{"t": 0.25, "name": "heel"}, {"t": 0.6, "name": "toe"}]


@pytest.fixture(scope="module")
def notify_library(tmp_path_factory):
    """The built-in clips (with their sidecars: the starts' and stops' roles are in them)
    with notifies on the walk, from its sidecar."""
    d = tmp_path_factory.mktemp("notify_clips")
    for f in [*ASSETS.glob("*.bvh"), *ASSETS.glob("*.clip.json")]:
        shutil.copy(f, d / f.name)
    (d / "walk.bvh.clip.json").write_text(json.dumps({"notifies": NOTIFIES}))
    return ClipLibrary.load(d)


def recorder(log, event):
    return lambda *a: log.append((event,) + a)


def test_on_checks_event_and_callback_at_once_and_off_removes(library):
    c = Controller(library)
    for event, cb, field in [("footstep", 5, "callback"), ("boom", print, "event"),
                             ("footstep", lambda foot: None, "callback"),
                             ("clip_end", lambda a, b, c: None, "callback"),
                             ("notify", "print", "callback")]:
        with pytest.raises(LocomotionError) as e:
            c.on(event, cb)
        assert e.value.where == field
    got = []
    cb = lambda *a: got.append(a)   # noqa: E731
    c.on("footstep", cb)
    c.on("footstep", lambda *a, **k: None)     # *args takes anything
    for _ in range(60):
        c.step(Input((0.0, 1.0)))
    n = len(got)
    assert n > 0
    c.off("footstep", cb)
    for _ in range(60):
        c.step()
    assert len(got) == n
    with pytest.raises(LocomotionError) as e:
        c.off("footstep", cb)
    assert e.value.where == "callback"
    with pytest.raises(LocomotionError):
        Crowd(library, 2).on("state", lambda old, new, t: None)   # a crowd passes i first


def test_clip_end_and_transitions_fire_at_their_steps(library):
    c = Controller(library)
    log = []
    for e in ("state", "clip_end", "transition"):
        c.on(e, recorder(log, e))
    steps = []
    for k in range(120):
        c.step(Input((0.0, 1.0)))
    c.queue("walk_back")
    c.queue("strafe_left")
    for k in range(400):
        seen = len(log)
        c.step(Input((0.0, 0.0)))
        steps.append((c.time, [x[0] for x in c.active_clips], log[seen:]))
    ends = [(t, ev) for t, _, evs in steps for ev in evs if ev[0] == "clip_end"]
    # the machine resumes the walk, which the idle input stops (a one-shot stop, issue 15)
    assert [ev[1] for _, ev in ends] == ["walk_back", "strafe_left", "stop_walk"]
    for t, ev in ends:
        # reported at the step's end time, the step at which the clip stopped playing
        k = next(j for j, (tt, _, _) in enumerate(steps) if tt == t)
        assert ev[2] == pytest.approx(t)
        assert ev[1] in steps[k - 1][1] and ev[1] not in steps[k][1]
    # every state change starts a transition at the same time, and each one ends once:
    # an inertialized one at once, a crossfade when the slots hold one clip again
    starts = [x for x in log if x[0] == "transition" and x[1] == "start"]
    states = [x for x in log if x[0] == "state"]
    assert [(s[2], s[3], s[5]) for s in starts] == [(s[1], s[2], s[3]) for s in states]
    open_ = None
    for t, clips, evs in steps:
        for ev in evs:
            if ev[0] != "transition":
                continue
            assert ev[4] in MODES
            if ev[1] == "start":
                assert open_ is None or ev[0] == "end"
                open_ = ev
            else:
                assert open_ is not None and ev[2:5] == open_[2:5]
                assert ev[5] == pytest.approx(t)
                interrupted = any(e[0] == "transition" and e[1] == "start" and e is not open_
                                  for e in evs)
                if ev[4] != "inertialize" and not interrupted and open_[5] != t - c.dt:
                    assert len(clips) == 1
                open_ = None


def _passes(t0, t1, m, begin, end):
    """Whether playback from t0 to t1 passed clip time m (wrapping at end to begin)."""
    if t1 >= t0:
        return t0 < m <= t1
    return t0 < m < end or begin <= m <= t1


def test_notifies_fire_when_playback_passes_them(notify_library):
    lib = notify_library
    assert lib.clips["walk"].notifies == ((0.25, "heel"), (0.6, "toe"))
    c = Controller(lib)
    log = []
    c.on("notify", recorder(log, "notify"))
    walk = c.store.index["walk"]
    begin, end = c.store.clip_wrap[walk]
    assert end > begin          # the walk loops by itself: wraps are playback too
    want = []
    for k in range(400):
        before = dict((n, t) for n, t, _ in c.active_clips)
        c.step(Input((0.0, 1.0), k > 300))
        after = dict((n, t) for n, t, _ in c.active_clips)
        if "walk" in before and "walk" in after:
            for n in NOTIFIES:
                if _passes(before["walk"], after["walk"], n["t"], begin, end):
                    want.append((n["name"], c.time))
    got = [(x[1], x[4]) for x in log if x[2] == "walk"]
    assert len(got) >= 8
    assert got == want
    assert all(x[3] == {"heel": 0.25, "toe": 0.6}[x[1]] for x in log)


def test_notifies_inside_a_blend_space(notify_library):
    c = Controller(notify_library, machine=BLEND_PATH)
    log = []
    c.on("notify", recorder(log, "notify"))
    for k in range(600):
        c.step(Input((0.0, 0.7 if k < 300 else 1.0), k > 450))
    heel = [x[4] for x in log if x[1] == "heel"]
    toe = [x[4] for x in log if x[1] == "toe"]
    assert len(heel) >= 5 and abs(len(heel) - len(toe)) <= 1
    # once per stride of the (blended) walk: the gaps are one cycle, never doubled
    gaps = np.diff(heel)
    assert gaps.min() > 0.5 * np.median(gaps)


def test_sidecar_notifies_are_validated(tmp_path, library):
    clip = library.clips["walk"].clip
    for bad, field in [({"notifies": {"t": 1}}, "notifies"),
                       ({"notifies": [{"t": 0.1}]}, "notifies[0]"),
                       ({"notifies": [{"t": "soon", "name": "x"}]}, "notifies[0].t"),
                       ({"notifies": [{"t": 99.0, "name": "x"}]}, "notifies[0].t"),
                       ({"notifies": [{"t": 0.1, "name": ""}]}, "notifies[0].name"),
                       ({"notifies": [{"t": 0.1, "name": "x", "at": 1}]}, "notifies[0]")]:
        p = tmp_path / "walk.bvh.clip.json"
        p.write_text(json.dumps(bad))
        with pytest.raises(LocomotionError) as e:
            sidecar.read(p, clip)
        assert f"'{field}'" in str(e.value)


def test_a_raising_listener_lets_the_step_and_the_others_finish(library):
    c = Controller(library)
    calls = []

    def bad(name):
        def cb(*a):
            calls.append(name)
            raise ValueError(name)
        return cb
    c.on("footstep", bad("first"))
    c.on("footstep", lambda *a: calls.append("ok"))
    c.on("footstep", bad("second"))
    raised = None
    for k in range(120):
        try:
            c.step(Input((0.0, 1.0)))
        except ValueError as e:
            raised = e
            break
    assert raised is not None and str(raised) == "first"
    assert isinstance(raised.__context__, ValueError) and str(raised.__context__) == "second"
    assert calls == ["first", "ok", "second"]
    assert c.steps == k + 1 and c.pose.positions[0, 2] > 0.1       # the step completed
    # update: all the frame's steps run, then the first error is raised
    before = c.steps
    with pytest.raises(ValueError):
        for _ in range(60):
            c.update(8 * c.dt)
    assert c.steps - before >= 8 and (c.steps - before) % 8 == 0


def test_crowd_events_pass_the_index_first_and_match_controllers(notify_library):
    lib = notify_library
    steps = 420
    move, run, facing, queued = random_inputs(N, steps, 1 / 60, seed=8)
    crowd = Crowd(lib, N)
    got = [[] for _ in range(N)]
    for e in ("state", "footstep", "clip_end", "transition", "notify"):
        crowd.on(e, lambda i, *a, e=e: got[i].append((e,) + tuple(
            x.tolist() if isinstance(x, np.ndarray) else x for x in a)))
    for k in range(steps):
        for (kk, i), clip in queued.items():
            if kk == k:
                crowd.queue(i, clip)
        crowd.step(move[k], run[k], facing[k])
    kinds = set()
    for i in range(N):
        c = Controller(lib)
        want = []
        for e in ("state", "footstep", "clip_end", "transition", "notify"):
            c.on(e, lambda *a, e=e: want.append((e,) + tuple(
                x.tolist() if isinstance(x, np.ndarray) else x for x in a)))
        for k in range(steps):
            if (k, i) in queued:
                c.queue(queued[(k, i)])
            f = facing[k, i]
            c.step(Input(tuple(move[k, i]), bool(run[k, i]), None if math.isnan(f) else f))
        assert got[i] == want, i
        kinds |= {w[0] for w in want}
    assert kinds == {"state", "footstep", "clip_end", "transition", "notify"}


def test_annotate_write_keeps_the_sidecars_notifies(tmp_path, capsys):
    from locomotion.cli import main
    walk = tmp_path / "walk.bvh"
    shutil.copy(ASSETS / "walk.bvh", walk)
    side = tmp_path / "walk.bvh.clip.json"
    side.write_text(json.dumps({"notifies": NOTIFIES}))
    assert main(["annotate", str(walk), "--write", "--json"]) == 0
    capsys.readouterr()
    written = json.loads(side.read_text())
    assert written["notifies"] == NOTIFIES and "contacts" in written
    assert ClipLibrary.load(tmp_path).clips["walk"].notifies == ((0.25, "heel"), (0.6, "toe"))
