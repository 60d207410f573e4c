"""Camera math (no GL): projection geometry, the follow camera's easing, orbit and zoom."""
import numpy as np
import pytest

from locomotion.render.camera import Camera, FollowCamera, look_at, perspective

SIZE = (640, 360)


def test_target_projects_to_the_centre_and_points_in_front():
    cam = Camera(np.array([1.0, 2.0, -4.0]), np.array([0.5, 1.0, 3.0]))
    px, front = cam.world_to_screen([cam.target], SIZE)
    assert np.allclose(px[0], (320, 180), atol=1e-6) and front[0]
    behind = cam.eye - (cam.target - cam.eye)
    assert not cam.world_to_screen([behind], SIZE)[1][0]


def test_projection_matches_pinhole_geometry():
    # camera at the origin looking down +Z (target ahead): a point h above the axis at
    # depth d lands f*h/d half-heights above the centre, f = 1/tan(fov/2)
    cam = Camera(np.zeros(3), np.array([0.0, 0.0, 5.0]), fov_y=60.0)
    d, h = 4.0, 0.7
    px, _ = cam.world_to_screen([[0.0, h, d]], SIZE)
    f = 1.0 / np.tan(np.radians(30.0))
    assert px[0, 1] == pytest.approx(180 - f * h / d * 180)
    # looking along +Z with +Y up, world +X is on the screen's left
    px, _ = cam.world_to_screen([[1.0, 0.0, d]], SIZE)
    assert px[0, 0] == pytest.approx(320 - f * 1.0 / d * 180)


def test_look_at_is_a_rigid_transform_and_handles_looking_straight_down():
    for eye, target in (((3, 2, 1), (0, 1, 0)), ((0, 5, 0), (0, 0, 0))):
        m = look_at(eye, target)
        r = m[:3, :3]
        assert np.allclose(r @ r.T, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
        assert np.allclose(m @ np.r_[eye, 1.0], [0, 0, 0, 1])
        z = (m @ np.r_[target, 1.0])[2]
        assert z == pytest.approx(-np.linalg.norm(np.subtract(eye, target)))


def test_perspective_maps_near_and_far_to_the_depth_range():
    p = perspective(45.0, 16 / 9, 0.1, 100.0)
    for depth, ndc in ((0.1, -1.0), (100.0, 1.0)):
        clip = p @ np.array([0.0, 0.0, -depth, 1.0])
        assert clip[2] / clip[3] == pytest.approx(ndc)


def test_follow_camera_sits_behind_the_heading():
    fc = FollowCamera(distance=4.0, pitch=0.0, focus_height=1.0)
    for yaw in (0.0, 1.0, -2.5):
        fc.snap(np.array([2.0, 0.0, 3.0]), yaw)
        facing = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
        cam = fc.camera
        assert np.allclose(cam.target, [2.0, 1.0, 3.0])
        assert np.allclose(cam.eye, cam.target - 4.0 * facing)
        assert np.allclose(fc.ground_forward, facing)


def test_follow_camera_eases_towards_heading_and_target():
    fc = FollowCamera(yaw_halflife=0.5, follow_halflife=0.1)
    fc.snap(np.zeros(3), 0.0)
    fc.update(np.array([1.0, 0.0, 0.0]), 1.0, dt=0.5)   # one yaw half-life
    assert fc.yaw == pytest.approx(0.5)
    assert 0.9 < fc.focus[0] < 1.0                      # five follow half-lives
    for _ in range(600):
        fc.update(np.array([1.0, 0.0, 0.0]), 1.0, dt=1 / 60)
    assert fc.yaw == pytest.approx(1.0, abs=1e-6) and fc.focus[0] == pytest.approx(1.0)


def test_follow_camera_takes_the_short_way_round():
    fc = FollowCamera(yaw_halflife=0.3)
    fc.snap(np.zeros(3), np.radians(170))
    fc.update(np.zeros(3), np.radians(-170), dt=0.05)
    # 20 degrees across the +-180 seam, not 340 the other way
    assert abs(fc.yaw) > np.radians(170)


def test_orbit_holds_off_the_auto_follow_then_it_resumes():
    fc = FollowCamera(hold=1.0, yaw_halflife=0.2)
    fc.snap(np.zeros(3), 0.0)
    fc.orbit(0.8, 0.1)
    assert fc.yaw == pytest.approx(0.8)
    for _ in range(30):                                  # 0.5 s: still held
        fc.update(np.zeros(3), 0.0, dt=1 / 60)
    assert fc.yaw == pytest.approx(0.8)
    for _ in range(240):                                 # 4 s later: back behind
        fc.update(np.zeros(3), 0.0, dt=1 / 60)
    assert abs(fc.yaw) < 1e-3


def test_pitch_and_zoom_are_clamped():
    fc = FollowCamera(distance=4.0)
    fc.orbit(0.0, 10.0)
    assert fc.pitch < np.pi / 2
    fc.orbit(0.0, -20.0)
    assert fc.camera.eye[1] > -1.0   # never far under the floor
    fc.zoom(1e-3)
    assert fc.distance >= 1.0
    fc.zoom(1e6)
    assert fc.distance <= 60.0


def test_follow_camera_is_deterministic():
    def run():
        fc = FollowCamera()
        fc.snap(np.zeros(3), 0.0)
        for i in range(100):
            fc.update(np.array([0.01 * i, 0.0, 0.02 * i]), 0.01 * i, dt=1 / 60)
        return fc.camera.eye
    assert np.array_equal(run(), run())


def test_screen_to_ray_inverts_world_to_screen():
    cam = Camera(np.array([2.0, 1.5, -3.0]), np.array([0.0, 0.9, 0.5]))
    points = np.array([[0.3, 0.0, 1.0], [-1.0, 1.2, 2.0], [0.0, 0.9, 0.5]])
    px, _ = cam.world_to_screen(points, SIZE)
    origin, direction = cam.screen_to_ray(px, SIZE)
    assert np.allclose(origin, cam.eye) and np.allclose(np.linalg.norm(direction, axis=1), 1.0)
    to_point = points - cam.eye
    along = np.einsum("ij,ij->i", to_point, direction)
    assert np.allclose(cam.eye + along[:, None] * direction, points, atol=1e-6)
