"""Issue 13 item 4, ground: the helpers (locomotion.ground), the checked sampler, the
controller and crowd on a 10 degree slope and on 15 x 30 cm stairs walked up and down (feet
on the surface, none below it, knees bending forward, a smooth pelvis), the CLI flag, the
demo key and the rendered ground."""
import json

import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, Crowd, Input
from locomotion import ground as G
from locomotion.analysis import motion_quality as MQ
from locomotion.analysis import skate as SK
from locomotion.control import simulate as sim
from locomotion.errors import LocomotionError

EDGE_M = 0.01   # a point this close to a stair's edge may count as on either step


@pytest.fixture(scope="module")
def library():
    return ClipLibrary.builtin()


# ---------------------------------------------------------------- helpers
def test_helpers_heights_and_normals():
    x, z = np.array([0.0, 1.0, -2.0, 0.3]), np.array([0.0, 2.0, 0.5, -0.1])
    h, n = G.flat(0.5)(x, z)
    assert np.all(h == 0.5) and np.allclose(n, [0, 1, 0])
    h, n = G.slope(10.0)(x, z)
    assert np.allclose(h, np.tan(np.radians(10)) * z)
    yaw = 0.7
    h, n = G.slope(10.0, yaw)(x, z)
    assert np.allclose(h, np.tan(np.radians(10)) * (np.sin(yaw) * x + np.cos(yaw) * z))
    assert np.allclose(np.linalg.norm(n, axis=-1), 1) and np.allclose(np.degrees(np.arccos(n[:, 1])), 10)
    # the normal is perpendicular to the surface: along the rise it tilts back
    assert np.dot(n[0], [np.sin(yaw), 0, np.cos(yaw)]) < 0
    h, _ = G.stairs(0.15, 0.3)(np.zeros(6), np.array([-0.5, -0.01, 0.0, 0.29, 0.3, 0.95]))
    assert np.allclose(h, [0, 0, 0.15, 0.15, 0.3, 0.6])
    h, _ = G.stairs(0.15, 0.3, np.pi / 2)(np.array([0.31]), np.array([5.0]))   # rises along +x
    assert np.allclose(h, [0.3])
    assert np.shape(G.slope(5)(1.0, 2.0)[0]) == ()                            # a single point


def test_heightfield_is_bilinear_with_gradient_normals():
    heights = np.array([[0.0, 1.0, 2.0], [1.0, 3.0, 2.0]])          # heights[ix, iz]
    fn = G.heightfield(heights, 0.5, origin=(1.0, -1.0))
    h, n = fn(np.array([1.0, 1.5, 1.25, 1.25]), np.array([-1.0, -0.5, -0.75, 0.25]))
    assert np.allclose(h, [0.0, 3.0, (0 + 1 + 1 + 3) / 4, (3 + 2 + 1 + 2) / 4])
    e = 1e-6
    x, z = np.array([1.2]), np.array([-0.6])
    gx = (fn(x + e, z)[0] - fn(x - e, z)[0]) / (2 * e)
    gz = (fn(x, z + e)[0] - fn(x, z - e)[0]) / (2 * e)
    want = np.array([-gx[0], 1.0, -gz[0]])
    assert np.allclose(fn(x, z)[1][0], want / np.linalg.norm(want))


@pytest.mark.parametrize("spec, message", [
    ("hill:3", "unknown ground"), ("slope:x", "numbers"), ("stairs:0.15", "2 to 3 values"),
    ("stairs:0.15,0", "step_depth"), ("slope:95", "degrees")])
def test_parse_errors_name_the_flag(spec, message):
    with pytest.raises(LocomotionError) as e:
        G.parse(spec)
    assert e.value.where == "--ground" and message in e.value.what


@pytest.mark.parametrize("fn, message", [
    (3.0, "must be a function"), (lambda x, z: 0.0, "shape"),
    (lambda x, z: np.full(np.shape(x), np.nan), "not finite"),
    (lambda x, z: (0 * x, np.zeros(np.shape(x) + (2,))), "normals"),
    (lambda x, z: 1 / 0, "ZeroDivisionError")])
def test_bad_ground_functions_are_refused_naming_ground(library, fn, message):
    with pytest.raises(LocomotionError) as e:
        Controller(library, ground=fn)
    assert e.value.where == "ground" and message in e.value.what


def test_heights_only_function_gets_normals_and_is_called_once_per_step(library):
    calls = []
    slope = np.tan(np.radians(8.0))

    def fn(x, z):
        calls.append(np.shape(x))
        return slope * np.asarray(z)
    crowd = Crowd(library, 3, ground=fn)
    before = len(calls)
    move = np.tile([0.0, 1.0], (3, 1))
    for _ in range(5):
        crowd.step(move, np.zeros(3, bool))
    assert len(calls) - before == 5                      # one call per step, all characters
    assert calls[-1][0] == 3                              # rows of characters
    y = crowd.root_position[:, 1]
    assert np.allclose(y, slope * crowd.root_position[:, 2], atol=0.01)


# ---------------------------------------------------------------- acceptance
def _surface_errors(pos, rest, fn):
    """Per frame: the point's height over its rest above the ground under it, read both as
    the distance to the nearest surface within EDGE_M horizontally (a point on a stair's
    edge is on the step) and over the lowest surface there (for "below")."""
    x, z = pos[..., 0], pos[..., 2]
    near = np.stack([fn(x + dx, z + dz)[0] for dx, dz in
                     ((0, 0), (EDGE_M, 0), (-EDGE_M, 0), (0, EDGE_M), (0, -EDGE_M))], -1)
    h = pos[..., 1] - rest
    over = h[..., None] - near
    return np.abs(over).min(-1) * np.sign(over[..., 0]), h - near.min(-1)


def _check_walk(joints, contacts, yaw, lock, fn, raw=0.02):
    """The acceptance properties of a walk on uneven ground (a run: at most `raw` m of
    pelvis height change a step)."""
    dist, below = [], []
    for g, toe, (ra, rt) in zip(lock.legs, lock.toes, lock.rest):
        da, ba = _surface_errors(joints[:, g.ankle], ra, fn)
        dt, bt = _surface_errors(joints[:, toe], rt, fn)
        # the foot's lowest point: the ankle's or the toe's
        dist.append(np.where(np.abs(da) < np.abs(dt), da, dt))
        below.append(np.minimum(ba, bt))
    dist, below = np.stack(dist, -1), np.stack(below, -1)
    assert contacts.sum() > 50
    assert np.abs(dist[contacts]).max() <= 0.01           # feet in contact on the surface
    assert below.min() >= -0.01                            # no foot into it
    report = MQ.knees(joints, [(g.hip, g.knee, g.ankle) for g in lock.legs], yaw).report()
    assert report["ok"] and report["backward_frames"] == 0, report
    # no step-rise jump: no step of a walk changes the pelvis height by more than 2 cm (60
    # Hz; a run's pelvis is not held back: it would lag a run down stairs), nor departs more
    # than 2 cm from the steady climb (or descent) around it, the mean change over 0.5 s
    rate = np.diff(joints[:, lock.body, 1])
    steady = np.convolve(rate, np.ones(31) / 31, mode="same")
    assert np.abs(rate - steady)[15:-15].max() <= 0.02
    assert np.abs(rate).max() <= raw


WALKS = {   # ground, start, heading, move: up walks toward the rise, down away from it
    "slope up": (G.slope(10.0), (0.0, 0.0, 0.0), 0.0, (0.0, 1.0)),
    "slope down": (G.slope(10.0), (0.0, 0.0, 6.0), np.pi, (0.0, -1.0)),
    "stairs up": (G.stairs(0.15, 0.3), (0.0, 0.0, -1.0), 0.0, (0.0, 1.0)),
    "stairs down": (G.stairs(0.15, 0.3), (0.0, 0.0, 7.0), np.pi, (0.0, -1.0)),
}


PACES = {   # stick magnitude, play rate: the slower cadences land their feet as the full one
    "full": (1.0, 1.0), "stick 0.4": (0.4, 1.0), "rate 0.5": (1.0, 0.5)}


@pytest.mark.parametrize("pace", list(PACES))
@pytest.mark.parametrize("walk", list(WALKS))
def test_walk_on_uneven_ground(library, walk, pace):
    fn, start, heading, move = WALKS[walk]
    magnitude, rate = PACES[pace]
    ctrl = Controller(library, ground=fn)
    ctrl.reset(start, heading)
    ctrl.play_rate = rate
    duration, events = sim.parse_script({"duration": 5.0, "events": [
        {"t": 0.0, "move": [0.0, 0.0]}, {"t": 0.3, "move": [magnitude * m for m in move]}]})
    tr = sim.run(ctrl, duration, events)
    _check_walk(tr["joints"], tr["contacts"], tr["root_yaw"], ctrl.foot_lock, fn)
    root = tr["root_pos"]
    want = fn(*root[-1, ::2])[0] - fn(*root[0, ::2])[0]
    assert abs(want) > (0.5 if pace == "full" else 0.2)    # it went up (down) the ground
    if walk.startswith("slope"):
        assert -0.25 < root[-1, 1] - root[0, 1] - want < 0.1
    else:
        # on stairs the root keeps low enough for the leg on the lower step, up to two
        # stairs behind going up: over the last 2 s (a sawtooth of a stair a step) it is
        # about two stairs under the ground beneath it going up, at most two over going down
        # (its descent held back so that the pelvis falls at most 2 cm a step)
        gap = (root[:, 1] - fn(root[:, 0], root[:, 2])[0])[-120:]
        assert -0.45 < gap.min() and gap.max() < 0.3 and abs(gap.mean()) < 0.35


@pytest.mark.parametrize("walk", list(WALKS))
def test_play_rate_half_on_uneven_ground(library, walk):
    """At play rate 0.5 the root travels at half the speed up (down) the slope and the stairs,
    and the feet the controller reports in contact slide no more than at full rate (their
    mean horizontal speed, m/s, with the flat floor's tolerance: test_game_character)."""
    fn, start, heading, move = WALKS[walk]
    speed, slide = {}, {}
    for rate in (1.0, 0.5):
        ctrl = Controller(library, ground=fn)
        ctrl.reset(start, heading)
        ctrl.play_rate = rate
        duration, events = sim.parse_script({"duration": 5.0, "events": [
            {"t": 0.0, "move": [0.0, 0.0]}, {"t": 0.3, "move": list(move)}]})
        tr = sim.run(ctrl, duration, events)
        frames = np.arange(len(tr["joints"])) >= 120      # walking steadily
        root = tr["root_pos"][frames][:, ::2]
        speed[rate] = np.linalg.norm(root[-1] - root[0]) / ((len(root) - 1) * ctrl.dt)
        slide[rate] = SK.trace_contact_speed(tr, frames, horizontal=True).mean
    assert speed[0.5] / speed[1.0] == pytest.approx(0.5, abs=0.03)
    assert slide[0.5] <= slide[1.0] + 0.002


@pytest.mark.parametrize("pace", list(PACES))
def test_slowed_walk_on_the_flat_floor_plants_its_feet_on_it(library, pace):
    """The flat floor (ground=None, the flat code) at a slowed cadence: feet land and lift at
    the clips' pace, so they are planted on the floor as at full pace."""
    magnitude, rate = PACES[pace]
    ctrl = Controller(library)
    ctrl.play_rate = rate
    duration, events = sim.parse_script({"duration": 5.0, "events": [
        {"t": 0.0, "move": [0.0, 0.0]}, {"t": 0.3, "move": [0.0, magnitude]}]})
    tr = sim.run(ctrl, duration, events)
    _check_walk(tr["joints"], tr["contacts"], tr["root_yaw"], ctrl.foot_lock, G.flat(0.0))


@pytest.mark.parametrize("kind, seed", [(k, s) for k in ("slope", "stairs") for s in range(6)])
def test_crowd_of_sixteen_with_different_inputs(library, kind, seed):
    """A crowd of 64 (four of 16) from random starts (standing anywhere on the ground, by a
    stair's edge too, or on the flat floor before the stairs), walking up and down; on the
    slope at random stick magnitudes and play rates too (on stairs the walks above check the
    slowed cadences: a crowd's rows walking down onto the flat floor would check its landing,
    which holds a foot up to 1 cm over it at full pace already)."""
    fn = G.slope(10.0) if kind == "slope" else G.stairs(0.15, 0.3)
    N = 64
    rng = np.random.default_rng(seed)
    crowd = Crowd(library, N, ground=fn)
    start = np.zeros((N, 3))
    start[:, 0] = np.arange(N) * 1.5
    start[:, 2] = rng.uniform(-1.0, 4.0, N)
    up = rng.random(N) < 0.5
    heading = np.where(up, 0.0, np.pi)
    crowd.reset(slice(None), start, heading)
    # on the slope a quarter at full magnitude and rate, the others slowed by the stick
    # (analog speed) or the play rate (both slow the cadence)
    slowed = np.arange(N) % 4 if kind == "slope" else np.zeros(N, int)
    magnitude = np.where(slowed == 1, rng.uniform(0.3, 1.0, N), 1.0)
    crowd.set_play_rate(slowed == 2, rng.uniform(0.5, 1.0, N)[slowed == 2])
    crowd.set_play_rate(slowed == 3, 0.5)
    move = np.stack([np.zeros(N), np.where(up, 1.0, -1.0) * magnitude], -1)
    run = (rng.random(N) < 0.2) & (kind == "slope")   # stairs are walked (a run strides over 3)
    T = 240
    joints = np.zeros((T, N) + crowd.positions.shape[1:])
    contacts = np.zeros((T, N, 2), bool)
    yaw = np.zeros((T, N))
    for k in range(T):
        crowd.step(move if k > 10 else np.zeros((N, 2)), run)
        joints[k], contacts[k], yaw[k] = crowd.positions, crowd.contacts, crowd.heading
    for i in range(N):
        _check_walk(joints[:, i], contacts[:, i], yaw[:, i], crowd.foot_lock, fn,
                    0.025 if run[i] else 0.02)


def test_crowd_rows_match_controllers_and_threads_agree(library):
    """A crowd row is the controller on the same input; the parallel kernels give the same
    bits for any thread count (a crowd large enough to run them)."""
    import numba
    fn = G.stairs(0.15, 0.3, 0.4)
    N = 260
    move = np.tile([0.3, 1.0], (N, 1)) * np.linspace(0.2, 1.0, N)[:, None]
    runs = []
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        crowd = Crowd(library, N, ground=fn, threads=threads)
        assert crowd.parallel == (threads > 1)
        for _ in range(40):
            crowd.step(move, np.zeros(N, bool))
        runs.append(crowd.positions.copy())
    assert np.array_equal(runs[0], runs[1])
    ctrl = Controller(library, ground=fn)
    for _ in range(40):
        ctrl.step(Input(move=tuple(move[-1])))
    assert np.allclose(ctrl.pose.positions, runs[0][-1], atol=1e-9)


@pytest.mark.parametrize("h", [0.5, -1.3])
def test_flat_default_is_the_flat_floor(library, h):
    """ground=None keeps y = 0 (the flat code path); a flat ground at h lifts the same walk,
    turn and run by h, to rounding (feet on a level ground land as on the flat floor)."""
    a, b = Controller(library), Controller(library, ground=G.flat(h))
    for k in range(200):
        m = Input(move=(0.0, 1.0)) if k < 80 else Input(move=(0.9, 0.3), run=k > 140)
        a.step(m)
        b.step(m)
        assert np.abs(b.pose.positions - (0, h, 0) - a.pose.positions).max() < 1e-9, k
        assert a.contacts == b.contacts, k
    assert a.root_position[1] == 0.0 and b.root_position[1] == pytest.approx(h)


def test_foot_locking_switched_off_on_stairs_still_follows_them(library):
    """The ground follow without the foot lock (switched off mid-walk): the root keeps
    climbing the stairs, and switched back on the lock plants the feet again."""
    fn = G.stairs(0.15, 0.3)
    crowd = Crowd(library, 1, ground=fn)
    move = np.array([[0.0, 1.0]])
    for k in range(60):
        if k == 20:
            crowd.footlock = False
        crowd.step(move, np.zeros(1, bool))
    crowd.footlock = True
    gap = []
    for _ in range(60):
        crowd.step(move, np.zeros(1, bool))
        x, y, z = crowd.root_position[0]
        gap.append(y - fn(x, z)[0])
    # (kept low enough for the leg on the lower step: a sawtooth within about two stairs
    # under the ground)
    assert y > 0.5 and -0.4 < min(gap) and max(gap) < 0.1 and np.mean(gap) > -0.3
    assert crowd.foot_lock.locked.any()


def test_ground_under_root(library):
    crowd = Crowd(library, 2, ground=G.slope(10.0))
    crowd.reset(slice(None), [(0.0, 0.0, 2.0), (1.0, 0.0, -1.0)], 0.0)
    want = np.tan(np.radians(10)) * np.array([2.0, -1.0])
    assert np.allclose(crowd.ground_under_root(slice(None)), want)
    assert np.allclose(crowd.root_position[:, 1], want, atol=1e-9)   # reset stands on it
    assert np.allclose(Crowd(library, 1).ground_under_root(0), 0.0)


def test_teleport_stands_on_the_ground_and_walks_on(library):
    """A teleport up the slope: the root is put on the ground there, the pose relative to the
    root (horizontally) is kept, and the walk that follows keeps its feet on the surface."""
    fn = G.slope(10.0)
    ctrl = Controller(library, ground=fn)
    for _ in range(90):
        ctrl.step(Input(move=(0.0, 1.0)))
    before = ctrl.pose.positions - ctrl.root_position
    ctrl.teleport((2.0, 0.0, 5.0))
    assert abs(ctrl.root_position[1] - fn(2.0, 5.0)[0]) < 0.03
    after = ctrl.pose.positions - ctrl.root_position
    assert np.abs(after[:, ::2] - before[:, ::2]).max() < 1e-9
    duration, events = sim.parse_script({"duration": 2.0, "events": [
        {"t": 0.0, "move": [0.0, 1.0]}]})
    tr = sim.run(ctrl, duration, events)
    _check_walk(tr["joints"], tr["contacts"], tr["root_yaw"], ctrl.foot_lock, fn)


# ---------------------------------------------------------------- CLI
def test_simulate_ground_flag(tmp_path):
    from locomotion.cli import main
    script = tmp_path / "s.json"
    script.write_text(json.dumps({"duration": 3.0, "events": [{"t": 0, "move": [0, 1]}]}))
    rises = {}
    for spec in ("slope:10", "stairs:0.15,0.3", "flat:0.25"):
        out = tmp_path / f"{spec.split(':')[0]}.npz"
        assert main(["simulate", "--script", str(script), "--out", str(out), "--ground", spec]) == 0
        tr = np.load(out)
        rises[spec] = tr["root_pos"][:, 1]
    z = np.load(tmp_path / "slope.npz")["root_pos"][:, 2]
    assert np.allclose(rises["slope:10"], np.tan(np.radians(10)) * z, atol=0.05)
    assert rises["stairs:0.15,0.3"][-1] > 1.0 and np.allclose(rises["flat:0.25"], 0.25)


def test_simulate_bad_ground_is_one_error_line(tmp_path, capsys):
    from locomotion.cli import main
    script = tmp_path / "s.json"
    script.write_text(json.dumps({"duration": 1.0, "events": []}))
    out = tmp_path / "t.npz"
    assert main(["simulate", "--script", str(script), "--out", str(out), "--ground", "stairs:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --ground: ")
    assert not out.exists()


# ---------------------------------------------------------------- rendering and the demo
def test_slope_and_stairs_floors_draw_where_the_ground_is(library):
    from locomotion.render.camera import Camera
    from locomotion.render.offscreen import Offscreen
    from locomotion.render.renderer import Frame
    try:
        off = Offscreen((240, 160), samples=0)
    except Exception as e:  # no EGL / no Mesa on this machine
        pytest.skip(f"no headless OpenGL context (EGL): {e}")
    try:
        cam = Camera(np.array([-5.0, 2.0, 0.5]), np.array([0.0, 0.3, 1.0]))
        images = {}
        for name, fn in (("flat", None), ("slope", G.slope(10.0)), ("stairs", G.stairs(0.15, 0.3))):
            off.renderer.set_ground(fn)
            images[name] = off.render(Frame(cam)).astype(int)
        # where the flat floor lies ahead (+z, to the image's right), the raised ground covers
        # it nearer the camera: the pixels there differ, behind the origin (-z, left) they do not
        [(px, py)], _ = cam.world_to_screen([np.array([0.0, 0.0, 2.5])], (240, 160))
        [(qx, qy)], _ = cam.world_to_screen([np.array([0.0, 0.0, -1.0])], (240, 160))
        for name in ("slope", "stairs"):
            diff = np.abs(images[name] - images["flat"]).sum(-1)
            assert diff[int(py) - 8:int(py) + 8, int(px) - 8:int(px) + 8].mean() > 10, name
            if name == "stairs":      # flat behind the first riser
                assert diff[int(qy) - 4:int(qy) + 4, int(qx) - 4:int(qx) + 4].mean() < 3
        # the stairs' treads and risers shade differently: more distinct tones than the slope
        stairs = images["stairs"][int(py) - 20:int(py) + 20, int(px) - 20:int(px) + 20]
        assert np.ptp(stairs.sum(-1)) > 40
        off.renderer.set_ground(None)
        assert np.array_equal(off.render(Frame(cam)).astype(int), images["flat"])
    finally:
        off.release()


def test_demo_g_key_cycles_the_floor(library):
    import pygame

    from locomotion.app.demo import App
    try:
        app = App.headless((320, 200), library)
    except Exception as e:
        pytest.skip(f"no headless OpenGL context (EGL): {e}")
    try:
        seen = []
        for _ in range(3):
            app.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_g, mod=0))
            seen.append((app.floor_name, app.mode.ground, app.renderer.ground))
        assert [s[0].split()[0] for s in seen] == ["slope", "stairs", "flat"]
        assert seen[0][1] is not None and seen[0][2].fn is seen[0][1]
        assert seen[2][1] is None and seen[2][2] is None
        app.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_g, mod=0))
        c = app.mode.controller
        for _ in range(60):
            c.step(Input(move=(0.0, 1.0)))
        assert c.root_position[1] == pytest.approx(np.tan(np.radians(10)) * c.root_position[2], abs=0.03)
        assert any("floor: slope" in line for line in app.status_lines())
    finally:
        app.release()


def _sole_pitch(joints, contacts, lock, fn):
    """Pitch (degrees) of each planted, flat foot's ankle->toe line over the ground along it."""
    out = []
    for f, (g, toe) in enumerate(zip(lock.legs, lock.toes)):
        a, t = joints[:, g.ankle], joints[:, toe]
        v = t - a
        flat = np.hypot(v[:, 0], v[:, 2])
        rise = (fn(t[:, 0], t[:, 2])[0] - fn(a[:, 0], a[:, 2])[0]) / flat   # the ground's grade
        pitch = np.degrees(np.arctan2(v[:, 1], flat) - np.arctan(rise))
        out.append(pitch[contacts[:, f]])
    return np.concatenate(out)


def test_soles_turn_to_the_slope(library):
    """Planted on a 10 degree slope, a foot's sole lies on the slope as it lies on the flat
    floor (the ankle->toe line's pitch over the ground is the flat walk's); the tilt is at
    most 25 degrees: on a 35 degree slope the sole stays 10 degrees off it."""
    pitches = {}
    for deg in (0.0, 10.0, 35.0):
        fn = G.slope(deg)
        ctrl = Controller(library, ground=fn)
        duration, events = sim.parse_script({"duration": 3.0, "events": [{"t": 0.0, "move": [0.0, 0.4]}]})
        tr = sim.run(ctrl, duration, events)
        pitches[deg] = np.median(_sole_pitch(tr["joints"], tr["contacts"], ctrl.foot_lock, fn))
    assert abs(pitches[10.0] - pitches[0.0]) < 2.0
    assert abs(pitches[35.0] - pitches[0.0] + 10.0) < 3.0
