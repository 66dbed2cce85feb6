"""viewer.picking (projection, nearest pick, box, occlusion) and viewer.navigate."""
import numpy as np

from viewer.camera import Camera, frame
from viewer.navigate import ZOOM_STEP, Navigator
from viewer.picking import in_box, pick_nearest, visible_mask
from viewer.viewport import Viewport

SIZE = (200, 100)


def straight_camera():
    """From z = 10 towards the origin, 90 degrees vertical field of view."""
    return Camera(eye=[0.0, 0.0, 10.0], target=[0.0, 0.0, 0.0], fov=90.0, near=1.0, far=100.0)


def test_projection_and_view_plane_motion():
    vp = Viewport(straight_camera(), SIZE)
    pixels, depth, eye_depth = vp.project_depth(np.array([[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]]))
    np.testing.assert_allclose(pixels[0], [100.0, 50.0], atol=1e-12)
    # at depth 5 a 90-degree view spans 10 units over 100 pixels: 0.1 per pixel
    np.testing.assert_allclose(pixels[1], [100.0 + 50.0, 50.0 - 50.0], atol=1e-9)
    np.testing.assert_allclose(eye_depth, [10.0, 5.0])
    np.testing.assert_allclose(vp.eye_depth_from_buffer(depth), eye_depth, rtol=1e-9)
    np.testing.assert_allclose(vp.world_per_pixel([0, 0, 5]), 0.1, rtol=1e-12)
    np.testing.assert_allclose(vp.view_delta((10, -20), [0, 0, 5]), [1.0, 2.0, 0.0])
    np.testing.assert_allclose(vp.view_axis(), [0, 0, 1])


def test_pick_nearest_within_radius_and_visible():
    pixels = np.array([[10.0, 10.0], [14.0, 10.0], [50.0, 50.0]])
    assert pick_nearest(pixels, (11.0, 10.0)).index == 0
    assert pick_nearest(pixels, (13.0, 10.0)).index == 1
    assert not pick_nearest(pixels, (30.0, 30.0), radius=8).is_hit
    assert pick_nearest(pixels, (11.0, 10.0), visible=np.array([False, True, True])).index == 1
    # two vertices on one pixel: the one nearer the viewer
    same = np.array([[5.0, 5.0], [5.0, 5.0]])
    assert pick_nearest(same, (5, 5), depth=np.array([3.0, 1.0])).index == 1


def test_box_and_occlusion():
    pixels = np.array([[10.0, 10.0], [30.0, 40.0], [90.0, 10.0]])
    assert in_box(pixels, (50, 50), (0, 0)).tolist() == [0, 1]
    assert in_box(pixels, (0, 0), (50, 50), visible=np.array([False, True, True])).tolist() == [1]
    vp = Viewport(straight_camera(), SIZE)
    points = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, -2.0], [6.0, 0.0, -2.0], [0, 0, 30.0]])
    # a wall at z = 0 covering the left half of the image (window depth of eye depth 10)
    wall = np.ones((SIZE[1], SIZE[0]), np.float32)
    _, wall_depth, _ = vp.project_depth(np.array([[0.0, 0.0, 0.0]]))
    wall[:, :120] = wall_depth[0]
    seen = visible_mask(vp, points, wall)
    # in front of the wall; behind it; behind but beside it (x = 6 at depth 12: pixel 125);
    # behind the eye
    assert seen.tolist() == [True, False, True, False]


def test_navigation_orbit_pan_zoom_frame():
    points = np.random.default_rng(0).normal(size=(50, 3))
    start = frame(points, 2.0)
    nav = Navigator(start, points)
    nav.orbit(100.0, 0.0)
    np.testing.assert_allclose(nav.camera.distance, start.distance, rtol=1e-12)
    np.testing.assert_allclose(nav.camera.target, start.target)
    assert nav.camera.eye[1] == start.eye[1]  # a yaw about y keeps the height
    nav.orbit(0.0, 10_000.0)  # far past the pole: stops just short of it
    up = (nav.camera.eye - nav.camera.target) / nav.camera.distance
    assert 0.99 < up[1] < 1.0
    nav.zoom(2)
    np.testing.assert_allclose(nav.camera.distance, start.distance * ZOOM_STEP ** 2,
                               rtol=1e-12)
    assert nav.camera.near < nav.camera.distance - 1.0 < nav.camera.far
    before = nav.camera.target.copy()
    nav.pan(10.0, 0.0, 100)
    shift = nav.camera.target - before
    right = nav.camera.view_matrix()[0, :3]
    assert np.dot(shift, right) < 0 and abs(np.dot(shift, nav.camera.view_matrix()[1, :3])) < 1e-9
    direction = nav.camera.eye - nav.camera.target  # frame_all keeps where it looks from
    nav.frame_all(points + 100.0, 2.0)
    expected = frame(points + 100.0, 2.0, direction=direction, up=nav.camera.up)
    np.testing.assert_allclose(nav.camera.target, expected.target)
    np.testing.assert_allclose(nav.camera.eye, expected.eye)
