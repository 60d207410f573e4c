"""Every demo mode entered and rendered headless (EGL), driven by injected pygame events:
assertions on the mode's state and poses and on the pixels, never "it ran"."""
import numpy as np
import pygame
import pytest

from locomotion.app.demo import App

SIZE = (480, 320)
W, H = SIZE
STEP = 1.0 / 60.0


@pytest.fixture(scope="module")
def app(library):
    try:
        a = App.headless(SIZE, library)
    except Exception as e:  # no EGL / Mesa on this machine
        pytest.skip(f"no headless OpenGL context (EGL): {e}")
    yield a
    a.release()


def fresh(library, mode):
    try:
        return App.headless(SIZE, library, mode)
    except Exception as e:
        pytest.skip(f"no headless OpenGL context (EGL): {e}")


def key(app, k, down=True, mod=0):
    app.handle_event(pygame.event.Event(pygame.KEYDOWN if down else pygame.KEYUP, key=k, mod=mod))


def press(app, k):
    key(app, k)
    key(app, k, down=False)


def mouse(app, kind, pos, button=1, rel=(0, 0)):
    if kind == "motion":
        app.handle_event(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=rel, buttons=(1, 0, 0)))
    else:
        t = pygame.MOUSEBUTTONDOWN if kind == "down" else pygame.MOUSEBUTTONUP
        app.handle_event(pygame.event.Event(t, pos=pos, button=button))


def drag(app, start, end, button=1, steps=4):
    mouse(app, "down", start, button)
    last = np.asarray(start, float)
    for p in np.linspace(start, end, steps + 1)[1:]:
        mouse(app, "motion", tuple(int(v) for v in p), rel=tuple(int(v) for v in p - last))
        last = np.round(p)
    mouse(app, "up", end, button)


def run(app, seconds, frame_dt=STEP):
    for _ in range(int(round(seconds / frame_dt))):
        app.tick(frame_dt)


def figure_mask(img):
    """Pixels of the orange main character (ghosts are grey, the floor and sky unsaturated)."""
    img = img.astype(np.int32)
    return (img[..., 0] - img[..., 2] > 70) & (img[..., 0] > 120)


def project(app, points):
    px, front = app.view.world_to_screen(np.atleast_2d(points), app.size)
    assert front.all()
    return px


# ------------------------------------------------------------------------- every mode
def test_every_mode_renders_its_character_where_it_stands_with_a_hud(app):
    for name in app.mode_names:
        app.switch(name)
        run(app, 0.25)
        img = app.image()
        mask = figure_mask(img)
        # the crowd's overview frames a whole field: its orange character 0 is small there
        # (9-20 pixels as it turns edge-on or side-on to the camera)
        assert mask.sum() > (6 if name == "crowd" else 150), f"{name}: no character pixels"
        ys, xs = np.nonzero(mask)
        pos = app.mode.positions(1.0)
        hips = project(app, pos[app.body_root])[0]
        # the figure's pixels are centred near its projected hips (+-10% of the frame)
        assert abs(np.median(xs) - hips[0]) < 0.1 * W, name
        assert abs(np.median(ys) - hips[1]) < 0.1 * H + 0.12 * (ys.max() - ys.min()), name
        hud = img[:40, :160].astype(int)
        assert (hud.min(-1) > 220).sum() > 50, f"{name}: no HUD text at the top left"


def test_m_key_and_middle_mouse_cycle_the_modes(app):
    app.switch("locomotion")
    seen = [app.mode_name]
    for k in range(len(app.mode_names) - 1):
        if k % 2:
            mouse(app, "down", (10, 10), button=2)
            mouse(app, "up", (10, 10), button=2)
        else:
            press(app, pygame.K_m)
        seen.append(app.mode_name)
    assert seen == app.mode_names
    press(app, pygame.K_m)
    assert app.mode_name == "locomotion"
    key(app, pygame.K_m, mod=pygame.KMOD_SHIFT)
    assert app.mode_name == app.mode_names[-1]
    app.switch("locomotion")


def test_help_and_debug_overlays_toggle_and_draw(app):
    app.switch("locomotion")
    key(app, pygame.K_w)
    run(app, 1.0)
    key(app, pygame.K_w, down=False)
    plain = app.image().astype(int)
    press(app, pygame.K_F1)
    assert app.show_debug
    debug = app.image().astype(int)
    press(app, pygame.K_F1)
    # the root trail is yellow (high red and green, low blue) on the floor behind the figure
    trail = lambda im: ((im[..., 0] > 180) & (im[..., 1] > 160) & (im[..., 2] < 110)).sum()  # noqa: E731
    assert trail(debug) > trail(plain) + 30
    press(app, pygame.K_h)
    helped = app.image().astype(int)
    press(app, pygame.K_h)
    centre = (slice(H // 3, 2 * H // 3), slice(W // 4, 3 * W // 4))
    assert (helped[centre].min(-1) > 220).sum() > (plain[centre].min(-1) > 220).sum() + 200


def test_every_help_line_renders_in_the_hud_font(app):
    """No glyph of the help text is the font's missing-glyph box (arrows, for one, are)."""
    from locomotion.app.input import GLOBAL_HELP
    from locomotion.app.modes import MODES
    font = app.renderer.hud.font
    draw = lambda text: pygame.image.tobytes(font.render(text, True, (255, 255, 255)), "RGBA")  # noqa: E731
    missing = draw("\ue000")                      # a private-use code point: no font has it
    assert draw("\u2190") == missing              # the check does catch a missing arrow
    for line in GLOBAL_HELP + tuple(k for m in MODES for k in m.keys):
        bad = [ch for ch in set(line) if ch != " " and draw(ch) == missing]
        assert not bad, f"{line!r}: the HUD font has no glyph for {bad}"


# ------------------------------------------------------------------------- locomotion
def test_locomotion_keys_walk_run_and_turn_relative_to_the_camera(library):
    app = fresh(library, "locomotion")
    c = app.mode.controller
    key(app, pygame.K_w)
    run(app, 2.0)
    assert c.state == "walk"
    p_walk = c.root_position
    assert p_walk[2] > 1.5 and abs(p_walk[0]) < 0.2  # the camera starts behind: W is +Z
    key(app, pygame.K_LSHIFT)
    run(app, 2.0)
    assert c.state == "run"
    assert c.root_position[2] - p_walk[2] > 2.0 * (p_walk[2] - 0.0) * 0.9
    key(app, pygame.K_LSHIFT, down=False)
    key(app, pygame.K_w, down=False)
    key(app, pygame.K_a)                      # to the camera's left: the character turns left
    h0 = c.heading
    run(app, 1.5)
    assert c.heading - h0 > np.radians(45)
    key(app, pygame.K_a, down=False)
    run(app, 2.5)
    assert c.state == "idle"
    app.release()


def test_space_jumps_and_c_toggles_the_crouch_walk(library):
    app = fresh(library, "locomotion")
    c = app.mode.controller
    key(app, pygame.K_w)
    run(app, 1.5)
    press(app, pygame.K_c)
    assert c.parameter("crouch") is True
    run(app, 1.0)
    assert c.state == "crouch_walk"
    press(app, pygame.K_c)
    run(app, 1.0)
    assert c.state == "walk"
    press(app, pygame.K_SPACE)
    run(app, 0.1)
    assert c.state == "jump"
    run(app, 2.0)
    assert c.state == "walk"
    app.release()


def test_ctrl_keeps_the_facing_to_strafe_and_walk_back(library):
    app = fresh(library, "locomotion")
    c = app.mode.controller
    key(app, pygame.K_LCTRL)
    key(app, pygame.K_a)
    run(app, 1.5)
    assert c.state == "strafe_left" and abs(c.heading) < 0.05
    assert c.root_position[0] > 0.8                  # it moved to its left (+X), still facing +Z
    key(app, pygame.K_a, down=False)
    key(app, pygame.K_s)
    x = c.root_position[0]
    run(app, 1.5)
    assert c.state == "walk_back" and abs(c.heading) < 0.05
    assert c.root_position[2] < -0.8 and abs(c.root_position[0] - x) < 0.3
    app.release()


def test_e_waves_and_l_looks_at_the_mouse_on_the_floor(library):
    app = fresh(library, "locomotion")
    c = app.mode.controller
    s = c.crowd.s
    press(app, pygame.K_e)
    run(app, 0.5)
    assert s.layer_clip[0, 0] == c.store.find("wave") and s.layer_fade[0, 0] > 0.9
    hand = c.skeleton.names.index("RightHand")
    head = c.skeleton.names.index("Head")
    assert c.pose.positions[hand, 1] > c.pose.positions[head, 1] - 0.1   # the arm is up
    floor = np.array([2.0, 0.0, 1.0])
    mouse(app, "motion", tuple(int(v) for v in project(app, floor)[0]))
    key(app, pygame.K_l)
    run(app, 0.6)
    assert s.look_goal[0] == 1.0
    assert np.abs(s.look_target[0] - floor).max() < 0.1         # the floor under the mouse
    key(app, pygame.K_l, down=False)
    run(app, 0.1)
    assert s.look_goal[0] == 0.0
    app.release()


def test_right_drag_orbits_and_wheel_zooms_the_camera(app):
    app.switch("locomotion")
    yaw, dist = app.camera.yaw, app.camera.distance
    drag(app, (200, 150), (300, 150), button=3)
    assert app.camera.yaw != pytest.approx(yaw, abs=0.3)
    app.handle_event(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=2))
    assert app.camera.distance < dist * 0.85


def test_fixed_step_motion_does_not_depend_on_the_display_rate(library):
    slow, fast = fresh(library, "locomotion"), fresh(library, "locomotion")
    for a in (slow, fast):
        key(a, pygame.K_w)
    run(slow, 2.0, 1.0 / 24.0)     # 24 fps display
    run(fast, 2.0, 1.0 / 120.0)    # 120 fps display
    assert slow.steps == fast.steps == 120
    assert np.array_equal(slow.mode.controller.root_position, fast.mode.controller.root_position)
    # between steps the frame is interpolated: half a step on, half way between the postures
    fast.tick(STEP / 2)
    m = fast.mode
    prev, curr = m.controller.render_pose(0.0).positions, m.controller.pose.positions
    shown = m.controller.render_pose(fast.accumulator / STEP).positions
    np.testing.assert_allclose(shown, 0.5 * (prev + curr), atol=1e-9)
    assert np.abs(curr - prev).max() > 1e-3
    slow.release()
    fast.release()


# ------------------------------------------------------------------------- playback
def test_playback_pick_pause_step_and_scrub(app):
    app.switch("playback")
    m = app.mode
    first = m.clips[0][0]
    press(app, pygame.K_RIGHT)
    assert m.clips[0][0] != first and m.frame == 0
    press(app, pygame.K_LEFT)
    assert m.clips[0][0] == first
    press(app, pygame.K_SPACE)
    f = m.frame
    run(app, 0.3)
    assert m.frame == f and m.state == "paused"
    press(app, pygame.K_PERIOD)
    assert m.frame == f + 1
    before = m.positions(1.0).copy()
    img0 = app.image()
    drag(app, (100, 200), (340, 200))          # half the width: half the clip
    assert m.time == pytest.approx(min((f + 1) * m.clip.frame_time + 0.5 * m.duration, m.duration), abs=1e-6)
    after = m.positions(1.0)
    assert np.abs(after - before).max() > 0.05
    run(app, STEP)                               # the next frame shows it
    moved = np.abs(app.image().astype(int) - img0).sum(-1) > 30
    assert figure_mask(img0)[moved].sum() > 20
    press(app, pygame.K_SPACE)
    t = m.time
    run(app, 0.1)
    assert m.state == "playing" and m.time != t


# ------------------------------------------------------------------------- keyframes
def test_keyframes_hit_the_clip_at_keys_and_interpolate_between(app):
    app.switch("keyframes")
    m = app.mode
    press(app, pygame.K_SPACE)                   # pause, then place the time by hand
    k = 1
    for t, expect_equal in ((m.keyframes.times[k], True),
                            (m.keyframes.times[k] + 0.5 * m.spacing, False)):
        m.time = float(t)
        m._pose(jump=True)
        err = np.abs(m.positions(1.0) - (m.ghost_positions - (1.0, 0.0, 0.0))).max()
        assert (err < 1e-6) == expect_equal, (t, err)
    linear = m.positions(1.0).copy()
    press(app, pygame.K_k)
    assert m.smooth
    assert np.abs(m.positions(1.0) - linear).max() > 1e-4
    n = m.keyframes.num_keys
    press(app, pygame.K_UP)
    assert m.keyframes.num_keys > n
    press(app, pygame.K_SPACE)
    press(app, pygame.K_k)


# ------------------------------------------------------------------------- FK
def test_fk_click_picks_a_joint_and_keys_rotate_only_its_descendants(app):
    app.switch("fk")
    run(app, 0.5)                                # let the camera settle
    m = app.mode
    sk = m.skeleton
    fore = sk.index("RightForeArm")
    pos = m.positions(1.0)
    mouse(app, "down", tuple(int(v) for v in project(app, pos[fore])[0]))
    mouse(app, "up", (0, 0))
    assert m.joint == fore
    press(app, pygame.K_z)
    img0 = app.image().astype(int)
    key(app, pygame.K_RIGHT)
    run(app, 0.5)
    key(app, pygame.K_RIGHT, down=False)
    after = m.positions(1.0)
    below = set(j for j in range(sk.num_joints) if fore in sk.chain(j) and j != fore)
    moved = np.linalg.norm(after - pos, axis=1) > 1e-3
    assert below and all(moved[j] for j in below)
    assert not any(moved[j] for j in range(sk.num_joints) if j not in below)
    assert m.turned(fore) == pytest.approx(45.0, abs=1.0)   # 90 deg/s for 0.5 s
    hand = sk.index("RightHand")
    assert np.linalg.norm(after[hand] - after[fore]) == pytest.approx(np.linalg.norm(pos[hand] - pos[fore]))
    assert np.abs(app.image().astype(int) - img0).sum() > 1000
    press(app, pygame.K_r)
    np.testing.assert_allclose(m.positions(1.0), pos, atol=1e-9)


# ------------------------------------------------------------------------- CCD
def test_ccd_dragging_the_target_moves_the_hand_there(app):
    app.switch("ccd")
    run(app, 0.5)
    m = app.mode
    hand = m.joint
    start = m.positions(1.0)[hand].copy()
    px = project(app, m.target)[0]
    goal_px = (int(px[0] - 40), int(px[1] + 30))
    drag(app, tuple(int(v) for v in px), goal_px)
    run(app, 2 * STEP)
    # the target sits under the mouse, at the depth it had
    assert np.abs(project(app, m.target)[0] - goal_px).max() < 1.5
    reached = m.positions(1.0)[hand]
    assert np.linalg.norm(reached - m.target) < 0.01 and m.state == "reached"
    assert np.linalg.norm(reached - start) > 0.1
    # the cyan target marker is drawn where the target projects
    img = app.image().astype(int)
    cyan = (img[..., 2] > 170) & (img[..., 1] > 170) & (img[..., 0] < 120)
    ys, xs = np.nonzero(cyan)
    assert len(xs) > 10
    assert np.hypot(np.median(xs) - goal_px[0], np.median(ys) - goal_px[1]) < 12


def test_ccd_base_toggle_root_keeps_the_hips_pinned_keeps_the_foot(app):
    app.switch("ccd")
    m = app.mode
    press(app, pygame.K_r)
    hips = m.rest_world[app.body_root].copy()
    far = hips + (0.0, 0.3, 1.4)                 # beyond the arm: the body must lean to get near
    m.target = far
    run(app, 2 * STEP)
    pos = m.positions(1.0)
    assert m.base == app.body_root
    np.testing.assert_allclose(pos[app.body_root], hips, atol=1e-9)
    root_gap = np.linalg.norm(pos[m.joint] - far)
    press(app, pygame.K_b)
    assert m.base_mode == 1 and m.base in app.feet
    foot = m.rest_world[m.base].copy()
    m.target = far
    run(app, 2 * STEP)
    pos = m.positions(1.0)
    np.testing.assert_allclose(pos[m.base], foot, atol=1e-6)
    assert np.linalg.norm(pos[app.body_root] - hips) > 0.05   # the body swung about the foot
    assert np.linalg.norm(pos[m.joint] - far) < root_gap        # and got the hand nearer
    press(app, pygame.K_b)
    press(app, pygame.K_r)


def test_ccd_base_marker_shows_around_the_base_joint_in_both_base_modes(app):
    app.switch("ccd")
    m = app.mode
    for _ in range(2):
        run(app, 2 * STEP)
        img = app.image().astype(int)
        magenta = (img[..., 0] > 170) & (img[..., 2] > 170) & (img[..., 1] < 120)
        ys, xs = np.nonzero(magenta)
        base = project(app, m.positions(1.0)[m.base])[0]
        assert len(xs) > 20, f"base mode {m.base_mode}: no magenta ring"
        assert np.hypot(np.median(xs) - base[0], np.median(ys) - base[1]) < 15
        press(app, pygame.K_b)
    assert m.base_mode == 0


# ------------------------------------------------------------------------- interpolation
def test_posture_slider_moves_the_pose_from_a_to_b(app):
    app.switch("posture_interp")
    m = app.mode
    side = np.array([1.2, 0.0, 0.0])
    drag(app, (200, 200), (0, 200))
    run(app, STEP)
    np.testing.assert_allclose(m.positions(1.0), m.ghost_a + side, atol=1e-9)
    drag(app, (0, 200), (W - 1, 200))
    run(app, STEP)
    assert m.slider.value == 1.0
    np.testing.assert_allclose(m.positions(1.0), m.ghost_b - side, atol=1e-9)
    mouse(app, "down", (W // 2, 200))
    mouse(app, "up", (W // 2, 200))
    run(app, STEP)
    mid = m.positions(1.0)
    assert np.abs(mid - (m.ghost_a + side)).max() > 0.02 and np.abs(mid - (m.ghost_b - side)).max() > 0.02
    key(app, pygame.K_LEFT)
    run(app, 0.5)
    key(app, pygame.K_LEFT, down=False)
    assert m.slider.value == pytest.approx(0.5 - 0.25, abs=0.02)


def test_motion_interp_drag_changes_the_speed_while_it_plays(app):
    app.switch("motion_interp")
    m = app.mode
    press(app, pygame.K_r)
    drag(app, (100, 100), (0, 100))
    run(app, 0.5)

    def speed():
        p0 = m.blend.root_pos[0].copy()
        run(app, 1.0)
        return np.hypot(*(m.blend.root_pos[0] - p0)[[0, 2]])

    walk = speed()
    drag(app, (0, 100), (W - 1, 100))            # all the way to the second clip (run)
    run(app, 0.5)
    fast = speed()
    assert m.clips[1] == (m.set.names[1], 1.0)
    assert walk == pytest.approx(app.library.get(m.set.names[0]).ann.speed, rel=0.1)
    assert fast == pytest.approx(app.library.get(m.set.names[1]).ann.speed, rel=0.1)
    assert fast > walk + 0.5


# ------------------------------------------------------------------------- transition
def text_rows(img, x0):
    """Row bands of bright HUD text right of x0 (underscore-only slivers join their line)."""
    bright = img[:, x0:].astype(int).min(-1) > 225
    rows = np.nonzero(bright.any(1))[0]
    bands = [list(b) for b in np.split(rows, np.nonzero(np.diff(rows) > 1)[0] + 1)]
    merged = []
    for b in bands:
        if merged and len(b) <= 2:
            merged[-1] += b
        else:
            merged.append(b)
    return merged


def test_transition_click_on_a_listed_clip_plays_it_next(library):
    app = fresh(library, "transition")
    m = app.mode
    app.tick(STEP)
    img = app.image()
    bands = text_rows(img, int(0.6 * W))      # the panel, right of the HUD lines
    assert len(bands) == 1 + len(m.names)       # title, then one line per clip
    k = m.names.index("walk")
    row = bands[1 + k]
    y = int(np.mean(row))
    xs = np.nonzero(img[y - 2:y + 3, int(0.6 * W):].astype(int).min(-1).max(0) > 225)[0] + int(0.6 * W)
    mouse(app, "down", (int(xs.mean()), y))
    mouse(app, "up", (int(xs.mean()), y))
    assert m.waiting() == ["walk"]
    # it is connected at the idle clip's blend window (3 s into it), then plays
    played = []
    for _ in range(int(4.0 / STEP)):
        app.tick(STEP)
        played.append((m.state, [n for n, _ in m.clips]))
    assert ("queue", ["walk"]) in played
    assert np.linalg.norm(m.controller.root_position) > 0.5     # the walk moved it on
    # a click elsewhere queues the highlighted clip and moves the highlight on
    h = m.highlight
    mouse(app, "down", (20, H - 20))
    mouse(app, "up", (20, H - 20))
    assert m.waiting()[-1] == m.names[h] and m.highlight == (h + 1) % len(m.names)
    app.release()


def test_transition_t_cycles_the_mode_and_keeps_the_place(app):
    app.switch("transition")
    m = app.mode
    press(app, pygame.K_5)
    run(app, 1.0)
    where, heading = m.controller.root_position, m.controller.heading
    seen = [m.transition_mode]
    for _ in range(3):
        press(app, pygame.K_t)
        seen.append(m.transition_mode)
        np.testing.assert_allclose(m.controller.root_position, where, atol=1e-9)
        assert m.controller.heading == pytest.approx(heading)
    assert seen == ["machine", "overlap", "endpose", "inertialize"]
    press(app, pygame.K_t)
    assert m.transition_mode == "machine"


# ------------------------------------------------------------------------- crowd
def character_blobs(img, min_pixels=4):
    """Coloured (saturated) pixels, the characters' (floor, sky, HUD text and panels are
    grey), and how many separate blobs they make (pygame's connected components)."""
    im = img.astype(np.int32)
    mask = (im.max(-1) - im.min(-1)) > 60
    surface = pygame.Surface(mask.shape[::-1], pygame.SRCALPHA)
    pygame.surfarray.pixels_alpha(surface)[:] = mask.T * 255
    blobs = pygame.mask.from_surface(surface).connected_components(min_pixels)
    return mask, len(blobs)


def test_crowd_draws_a_field_of_characters_and_plus_minus_change_the_count(library):
    from locomotion.app.modes.crowd import COUNTS, DEFAULT_COUNT
    app = fresh(library, "crowd")
    m = app.mode
    J = app.skeleton.num_joints
    assert m.count == DEFAULT_COUNT == 100 and m.crowd.n == 100
    run(app, 0.5)
    assert app.scene.bodies[0].positions.shape == (100, J, 3)   # one instanced batch
    many, many_blobs = character_blobs(app.image())
    # every character is in the frame: the overview camera frames the field
    px = project(app, m.crowd.positions[:, app.body_root])
    assert ((px >= 0) & (px < SIZE)).all()
    for k, expect in ((pygame.K_MINUS, 10), (pygame.K_KP_MINUS, 1), (pygame.K_MINUS, 1)):
        press(app, k)
        assert m.count == m.crowd.n == expect
        assert m.crowd.positions.shape == (expect, J, 3)
    run(app, 0.5)
    one, one_blobs = character_blobs(app.image())
    assert one_blobs <= 2 and one.sum() > 50          # one figure (an arm may part from it)
    assert many_blobs > 40 and many.sum() > 3 * one.sum()
    for k, expect in ((pygame.K_EQUALS, 10), (pygame.K_KP_PLUS, 100), (pygame.K_PLUS, 300)):
        press(app, k)                                 # "+" is Shift+= on most keyboards
        assert m.count == m.crowd.n == expect
    assert COUNTS[-1] >= 1000
    app.release()


def test_crowd_characters_wander_over_the_field_and_stay_inside_it(library):
    app = fresh(library, "crowd")
    c = app.mode.crowd
    start = c.root_position.copy()
    seen = set()
    for _ in range(8):
        run(app, 0.5)
        seen |= {c.state_names[s] for s in c.state}
        r = np.hypot(c.root_position[:, 0], c.root_position[:, 2])
        assert r.max() < app.mode.radius
    moved = np.hypot(*(c.root_position - start)[:, [0, 2]].T)
    assert np.mean(moved > 1.0) > 0.6                 # most have walked or run somewhere
    assert {"idle", "walk", "run"} <= seen
    # the leader's trail (F1) follows character 0
    assert np.allclose(app.mode.trail[-1], c.root_position[0])
    app.release()


def test_crowd_input_is_seeded_and_piecewise_constant_for_one_to_three_seconds():
    from locomotion.app.modes.crowd import Wander
    n, dt = 50, STEP
    a, b = Wander(n, 1e6), Wander(n, 1e6)            # a field too big to stray from
    pos, heading = a.start()
    np.testing.assert_array_equal(pos, b.start()[0])
    moves = []
    for _ in range(int(8.0 / dt)):
        move, run_ = a(pos, heading, dt)
        np.testing.assert_array_equal(move, b(pos, heading, dt)[0])
        moves.append(np.c_[move, run_].copy())
    changes = np.any(np.diff(np.array(moves), axis=0) != 0, axis=2)    # (steps - 1, n)
    gaps = []
    for k in range(n):
        steps = np.flatnonzero(changes[:, k])
        gaps += list(np.diff(np.r_[-1, steps]) * dt)  # the first input starts at step 0
    # an input holds 1-3 s (a stop drawn after a stop shows no change: a longer gap)
    assert min(gaps) > 1.0 - 1.5 * dt and 1.5 < np.median(gaps) < 3.0
    kinds = np.array(moves)[:, :, :2]
    assert (np.hypot(kinds[..., 0], kinds[..., 1]) == 0).any()      # some stop
    assert np.array(moves)[:, :, 2].any()                           # some run


def test_crowd_hud_shows_the_count_and_each_stage_in_ms_summed_over_the_frame(library):
    from locomotion.control.crowd import STAGES
    app = fresh(library, "crowd")
    m = app.mode
    app.image()
    app.tick(3 * STEP)                                # one frame of three fixed steps
    last = m.profile.last
    assert m.profile.steps == 3 and app.render_seconds > 0 and last["render"] > 0
    assert last["total"] > 0
    assert sum(last[k] for k in STAGES) == pytest.approx(last["total"], rel=1e-6)
    text = "\n".join(m.hud_lines())
    assert "100 characters" in text and "render" in text and "3 steps" in text
    for stage in STAGES + ("total",):
        assert stage in text, stage
    app.tick(0.0)                                     # a frame with no step costs nothing
    assert m.profile.steps == 0 and m.profile.last["total"] == 0.0
    # the block is drawn at the bottom left, one text row per line
    img = app.image()
    rows = text_rows(img[H // 2:, :W // 2], 0)
    assert len(rows) >= len(m.hud_lines())
    app.release()


def test_crowd_overview_camera_is_the_modes_own(library):
    app = fresh(library, "locomotion")
    cam = app.camera
    before = (cam.distance, cam.pitch, cam.max_distance, tuple(app.renderer.fog))
    app.switch("crowd")
    assert cam.distance > 1.5 * app.mode.radius and cam.pitch > 0.6
    press(app, pygame.K_PLUS)
    press(app, pygame.K_PLUS)                         # 1000: a field wider than 60 m
    far = cam.distance
    assert far > 60.0
    app.handle_event(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=-1))
    assert cam.distance > far                         # zooming out is not clamped back to 60
    app.handle_event(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=3))
    assert cam.distance < far
    app.switch("locomotion")
    assert (cam.distance, cam.pitch, cam.max_distance, tuple(app.renderer.fog)) == before
    app.release()


def test_crowd_g_key_cycles_the_floor_and_the_crowd_walks_on_it(library):
    """G in the crowd mode: flat -> slope -> stairs -> flat. Each character carries on from
    where it stands, on the new floor; the renderer draws that floor under the field."""
    from locomotion import ground as G
    app = fresh(library, "crowd")
    m = app.mode
    press(app, pygame.K_MINUS)                        # 10 characters: quick steps
    run(app, 0.5)
    flat_img = app.image().astype(int)
    seen = []
    for _ in range(3):
        where = m.crowd.root_position.copy()
        press(app, pygame.K_g)
        c = m.crowd
        assert c.n == m.count == 10
        assert np.array_equal(c.root_position[:, ::2], where[:, ::2])   # stood where it was
        seen.append((app.floor_name.split()[0], m.ground, app.renderer.ground))
        if m.ground is not None:
            assert c.ground_follow is not None and app.renderer.ground.fn is m.ground
            run(app, 1.5)
            # the roots follow the floor under them (smoothed: a root rises at most 0.8 m/s
            # beyond the slope, and on stairs kept low for the leg on the lower step: within
            # about two stairs), up and down the field
            under = m.ground(c.root_position[:, 0], c.root_position[:, 2])[0]
            assert np.abs(c.root_position[:, 1] - under).max() < 0.35
            assert np.ptp(under) > 0.5 and np.ptp(c.root_position[:, 1]) > 0.5
            # the raised floor is drawn: away from the characters the pixels differ
            img = app.image().astype(int)
            body = character_blobs(img)[0] | character_blobs(flat_img)[0]
            assert np.abs(img - flat_img).sum(-1)[~body].mean() > 5
        else:
            assert c.ground_follow is None and app.renderer.ground is None
            assert np.all(c.root_position[:, 1] == 0.0)
    assert [s[0] for s in seen] == ["slope", "stairs", "flat"]
    assert seen[0][1] is not G.slope and seen[0][1] is not seen[1][1]
    app.release()
