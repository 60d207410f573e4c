"""Headless pixel tests of the renderer (EGL offscreen): properties of the images, no golden
files. The character is a stick figure built here, so these run without mocap or assets."""
import numpy as np
import pytest

from locomotion import quat
from locomotion.model import Pose, Skeleton
from locomotion.render.camera import Camera
from locomotion.render.debug_draw import DebugDraw
from locomotion.render.figure import Figure
from locomotion.render.renderer import Bodies, Frame

W, H = 320, 180
SIZE = (W, H)
ORANGE = (0.9, 0.45, 0.2)

STICK = [("Hips", -1, (0, 0.95, 0)), ("Spine", 0, (0, 0.2, 0)), ("Chest", 1, (0, 0.25, 0)),
         ("Neck", 2, (0, 0.15, 0)), ("Head", 3, (0, 0.12, 0)),
         ("LeftArm", 2, (0.18, 0.1, 0)), ("LeftForeArm", 5, (0.0, -0.28, 0)),
         ("LeftHand", 6, (0.0, -0.25, 0)), ("RightArm", 2, (-0.18, 0.1, 0)),
         ("RightForeArm", 8, (0.0, -0.28, 0)), ("RightHand", 9, (0.0, -0.25, 0)),
         ("LeftUpLeg", 0, (0.1, -0.05, 0)), ("LeftLeg", 11, (0, -0.42, 0)),
         ("LeftFoot", 12, (0, -0.42, 0)), ("RightUpLeg", 0, (-0.1, -0.05, 0)),
         ("RightLeg", 14, (0, -0.42, 0)), ("RightFoot", 15, (0, -0.42, 0))]


@pytest.fixture(scope="module")
def skeleton():
    names, parents, offsets = zip(*STICK)
    return Skeleton(names, np.array(parents), np.array(offsets, float))


@pytest.fixture(scope="module")
def figure(skeleton):
    return Figure.from_skeleton(skeleton)


@pytest.fixture(scope="module")
def off():
    from locomotion.render.offscreen import Offscreen
    try:
        o = Offscreen(SIZE, samples=0)
    except Exception as e:  # no EGL / no Mesa on this machine
        pytest.skip(f"no headless OpenGL context (EGL): {e}")
    yield o
    o.release()


def walk_pose(skeleton, t, speed=1.3, yaw=0.0):
    """World positions of the stick figure walking along its facing: legs and arms swing
    about the hips' X axis at 1 Hz, the root advances speed * t."""
    pose = Pose.rest(skeleton)
    swing = 0.5 * np.sin(2 * np.pi * t)
    for name, sign in (("LeftUpLeg", 1), ("RightUpLeg", -1), ("LeftArm", -0.6), ("RightArm", 0.6)):
        pose.rotations[skeleton.index(name)] = quat.from_axis_angle(np.array([1.0, 0, 0]), sign * swing)
    pose.rotations[0] = quat.from_yaw(yaw)
    facing = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
    pose.translations[0] = pose.translations[0] + facing * speed * t
    return pose.world(skeleton)[1]


def side_camera(at=(0.0, 0.0, 0.0)):
    """A fixed camera 5 m to the character's right (-X), looking at it."""
    at = np.asarray(at, float)
    return Camera(at + (-5.0, 1.6, 0.0), at + (0.0, 0.8, 0.0))


def render(off, camera, bodies=(), overlay=None, hud=None, shadows=True):
    off.renderer.shadows = shadows
    try:
        return off.render(Frame(camera, bodies, overlay, hud)).astype(np.int32)
    finally:
        off.renderer.shadows = True


def character_mask(img, empty):
    """Pixels the character changed that are orange (saturated), not just darker floor."""
    changed = np.abs(img - empty).sum(-1) > 30
    return changed & (img[..., 0] - img[..., 2] > 60)


def test_read_returns_rgb_top_row_first(off):
    img = render(off, side_camera())
    assert img.shape == (H, W, 3)
    sky, floor = img[2].mean(0), img[-2].mean(0)
    assert sky[2] > sky[0] + 15            # bluish sky at the top
    assert abs(floor[2] - floor[0]) < 12   # grey floor at the bottom


def test_character_pixels_are_at_its_projected_root(off, skeleton, figure):
    root = np.array([0.6, 0.0, -0.8])      # off the camera's axis: not trivially central
    cam = Camera(np.array([-4.0, 1.7, 2.5]), np.array([0.0, 0.8, 0.0]))
    pos = walk_pose(skeleton, 0.0) + root
    img = render(off, cam, [Bodies(figure, pos, ORANGE)])
    mask = character_mask(img, render(off, cam))
    assert mask.sum() > 150
    ys, xs = np.nonzero(mask)
    [(px, py)], front = cam.world_to_screen([pos[0]], SIZE)
    assert front[0]
    assert abs(xs.mean() - px) < 0.1 * W and abs(ys.mean() - py) < 0.1 * H
    assert mask[int(py) - 3:int(py) + 4, int(px) - 3:int(px) + 4].any()


def test_shadow_darkens_the_floor_under_the_character(off, skeleton, figure):
    light = off.renderer.light_dir
    cam = Camera(np.array([0.0, 4.5, -3.5]), np.array([0.0, 0.3, 0.0]))
    pos = walk_pose(skeleton, 0.0)
    bodies = [Bodies(figure, pos, ORANGE)]
    lit = render(off, cam, bodies)
    unshadowed = render(off, cam, bodies, shadows=False)
    body = character_mask(unshadowed, render(off, cam))
    # where the shadow falls: the joints projected along the light onto the floor
    ground = pos - np.outer(pos[:, 1] / light[1], light)
    under, _ = cam.world_to_screen([ground[[0, 1, 2, 12, 15]].mean(0)], SIZE)
    # 2 m along X: the same checker tone and line pattern, well outside the shadow
    away, _ = cam.world_to_screen([ground[[0, 1, 2, 12, 15]].mean(0) + (2.0, 0.0, 0.0)], SIZE)
    def patch(img, p, r=6):
        x, y = int(p[0]), int(p[1])
        sel = ~body[y - r:y + r, x - r:x + r]
        return img[y - r:y + r, x - r:x + r][sel].mean()
    assert patch(lit, under[0]) < 0.85 * patch(unshadowed, under[0])
    assert abs(patch(lit, away[0]) - patch(unshadowed, away[0])) < 1.0
    assert patch(lit, under[0]) < 0.85 * patch(lit, away[0])


def test_walking_character_moves_across_a_fixed_camera(off, skeleton, figure):
    from locomotion.render.offscreen import render_frames
    cam = side_camera((0.0, 0.0, 0.6))
    frames = render_frames([Frame(cam, [Bodies(figure, walk_pose(skeleton, t), ORANGE)])
                            for t in (0.0, 0.5, 1.0)], offscreen=off)
    empty = render(off, cam)
    xs = [np.nonzero(character_mask(f.astype(np.int32), empty))[1].mean() for f in frames]
    # walking +Z seen from -X: +Z is on the screen's right; 0.65 m per step here
    assert xs[0] + 0.08 * W < xs[1] and xs[1] + 0.08 * W < xs[2]


def test_follow_camera_keeps_the_walker_in_the_middle(off, skeleton, figure):
    from locomotion.render.offscreen import follow_frames, render_frames
    yaw = 0.6
    poses = np.stack([walk_pose(skeleton, t, yaw=yaw) for t in np.arange(0, 2.0, 0.25)])
    frames = render_frames(follow_frames(figure, poses, np.full(len(poses), yaw), dt=0.25,
                                         colours=ORANGE), offscreen=off)
    for f in frames[2:]:
        xs = np.nonzero(f[..., 0].astype(int) - f[..., 2] > 60)[1]
        assert len(xs) > 100 and abs(xs.mean() - W / 2) < 0.1 * W


def test_floor_grid_lines_and_checkers_are_visible(off):
    # top-down view of the floor around the origin; lines lie on whole metres
    cam = Camera(np.array([0.0, 6.0, -0.01]), np.array([0.0, 0.0, 0.0]))
    img = render(off, cam).mean(-1)
    z = 0.35
    line_px, _ = cam.world_to_screen([[x, 0, z] for x in range(-2, 3)], SIZE)
    mid_px, _ = cam.world_to_screen([[x + 0.5, 0, z] for x in range(-3, 3)], SIZE)
    row = int(line_px[0, 1])
    # along the scanline: a dark line at every metre, between cells that alternate
    lines = np.array([img[row, int(round(x)) - 1:int(round(x)) + 2].min() for x in line_px[:, 0]])
    cells = np.array([img[row, int(x)] for x in mid_px[:, 0]])
    assert np.all(lines < np.minimum(cells[:-1], cells[1:]) - 8)
    diffs = np.diff(cells)
    assert np.all(np.abs(diffs) > 4) and np.all(diffs[:-1] * diffs[1:] < 0)


def test_hud_text_region_is_not_empty(off):
    cam = side_camera()
    plain = render(off, cam)
    hud = render(off, cam, hud=[(["mode: locomotion", "fps 60.0"], "topleft")])
    region = np.s_[0:50, 0:150]
    bright = (hud[region] > 215).all(-1)
    assert bright.sum() > 40                               # white text strokes
    assert not (plain[region] > 215).all(-1).any()
    assert (np.abs(hud - plain).sum(-1) > 0)[50:].sum() == 0   # nothing else changed
    right = render(off, cam, hud=[(["x"], "bottomright")])
    assert (np.abs(right - plain).sum(-1) > 0)[H // 2:, W // 2:].any()


def test_debug_overlay_draws_where_it_is_put(off):
    cam = side_camera()
    d = DebugDraw()
    d.ik_targets([[0.0, 1.0, 1.0]])
    plain = render(off, cam)
    img = render(off, cam, overlay=d)
    [(px, py)], _ = cam.world_to_screen([[0.0, 1.0, 1.0]], SIZE)
    changed = np.abs(img - plain).sum(-1) > 30
    ys, xs = np.nonzero(changed)
    assert changed.sum() > 10
    assert abs(xs.mean() - px) < 4 and abs(ys.mean() - py) < 4


@pytest.mark.parametrize("where", [(0.0, 1.0, 3.0), (1.4, 0.5, 2.5)])
def test_ray_cast_sphere_has_the_exact_projected_outline(off, where):
    # a sphere of radius r at distance d subtends a cone of half-angle asin(r / d); on the
    # screen its outline is the conic that cone cuts: check every pixel centre's ray
    cam = Camera(np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 1.0]), fov_y=50.0)
    centre, r = np.array(where), 0.4
    d = DebugDraw(unlit=1.0)
    d.spheres([centre], (1.0, 0.1, 0.1), r)
    img = render(off, cam, overlay=d, shadows=False)
    drawn = (img[..., 0] > 200) & (img[..., 1] < 80)
    ys, xs = np.mgrid[0:H, 0:W]
    _, rays = cam.screen_to_ray(np.c_[xs.ravel() + 0.5, ys.ravel() + 0.5], SIZE)
    to_c = centre - cam.eye
    cos = rays @ to_c / np.linalg.norm(to_c)
    inside = (cos > np.cos(np.arcsin(r / np.linalg.norm(to_c)))).reshape(H, W)
    assert inside.sum() > 500
    assert (drawn != inside).sum() < 0.02 * inside.sum()   # edge pixels only


def test_capsule_reaching_behind_the_camera_is_still_drawn(off):
    cam = Camera(np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 1.0]))
    a, b = np.array([0.3, 0.8, -2.0]), np.array([-0.3, 0.8, 4.0])   # a is behind the eye
    d = DebugDraw(unlit=1.0)
    d.segments([a], [b], (1.0, 0.1, 0.1), radius=0.05)
    img = render(off, cam, overlay=d, shadows=False)
    drawn = (img[..., 0] > 200) & (img[..., 1] < 80)
    for s in (0.5, 0.7, 0.9):                       # points of the segment in front of the eye
        [(x, y)], front = cam.world_to_screen([a + s * (b - a)], SIZE)
        assert front[0] and drawn[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2].any()


def test_many_characters_in_one_batch_all_appear(off, skeleton, figure):
    cam = Camera(np.array([0.0, 9.0, -9.0]), np.array([0.0, 0.0, 0.0]))
    base = walk_pose(skeleton, 0.0)
    offsets = [(x, 0.0, z) for x in (-3.0, 0.0, 3.0) for z in (-2.0, 2.0)]
    pos = np.stack([base + o for o in offsets])
    img = render(off, cam, [Bodies(figure, pos, ORANGE)])
    mask = character_mask(img, render(off, cam))
    roots, _ = cam.world_to_screen(pos[:, 0], SIZE)
    for x, y in roots:
        assert mask[int(y) - 6:int(y) + 7, int(x) - 6:int(x) + 7].any()


def test_rendering_is_deterministic(off, skeleton, figure):
    cam = side_camera()
    frame = [Bodies(figure, walk_pose(skeleton, 0.3), ORANGE)]
    assert np.array_equal(render(off, cam, frame), render(off, cam, frame))


def test_multisampled_target_reads_the_resolved_image(off, skeleton, figure):
    from locomotion.render.gl import RenderTarget
    target = RenderTarget(off.ctx, SIZE, samples=4)
    try:
        cam = side_camera()
        off.renderer.render(target.fbo, cam, [Bodies(figure, walk_pose(skeleton, 0.0), ORANGE)])
        aa = target.read().astype(np.int32)
        plain = render(off, cam, [Bodies(figure, walk_pose(skeleton, 0.0), ORANGE)])
        assert aa.shape == plain.shape
        assert np.abs(aa - plain).mean() < 3.0   # same picture, smoother edges
    finally:
        target.release()


def test_render_benchmark_prints_one_json_object(off):
    import json
    import math
    import subprocess
    import sys
    from conftest import ROOT
    r = subprocess.run([sys.executable, "-m", "locomotion.bench", "render", "--json", "--quick"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert obj["size"] == [1280, 720] and set(obj["characters"]) == {"1", "1+overlay+hud", "100"}
    for res in obj["characters"].values():
        assert all(math.isfinite(v) and v > 0 for v in res.values())
        assert res["p90_ms"] >= res["median_ms"]
    assert obj["readback_ms"] > 0 and obj["gif_frame_640x360_msaa4_ms"] > 0


def test_benchmark_crowd_is_a_grid_of_walkers(skeleton):
    from locomotion.bench.render import crowd
    poses = np.stack([walk_pose(skeleton, t) for t in np.linspace(0, 1, 9)])
    c = crowd(poses, 3, 10, root=0, spacing=2.0)
    assert c.shape == (10,) + poses.shape[1:]
    roots = c[:, 0] * (1, 0, 1)
    # 4 x 4 grid cells 2 m apart, centred; heights and limb shapes kept
    assert np.allclose(np.sort(np.unique(roots[:, 0].round(6))), [-3, -1, 1, 3])
    assert np.allclose(c[:, :, 1], poses[(3 + 7 * np.arange(10)) % 9][:, :, 1])


def test_two_contexts_in_one_process_do_not_mix(off, skeleton, figure):
    from locomotion.render.offscreen import Offscreen
    cam = side_camera()
    frame = Frame(cam, [Bodies(figure, walk_pose(skeleton, 0.2), ORANGE)], None,
                  [(["first context"], "topleft")])
    before = off.render(frame)
    other = Offscreen(SIZE, samples=0)   # creating a context makes it current
    try:
        theirs = other.render(Frame(cam, [], None, [(["second context, other text"], "topleft")]))
        assert np.array_equal(off.render(frame), before)
        assert not np.array_equal(theirs, before)
    finally:
        other.release()
    assert np.array_equal(off.render(frame), before)
