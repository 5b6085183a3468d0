"""The overhead camera and its renderer (cinav.hose.camera; thesis 4.3.1, 4.3.2)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import ConfigError, InputError
from cinav.hose.camera import (
    OverheadCamera,
    RenderParams,
    hose_heights,
    render,
    render_overlay,
    robot_corners,
)
from cinav.hose.perception import Perception
from cinav.hose.state import HoseState


def straight_state(x0: float = 0.9, y0: float = 0.0) -> HoseState:
    s = np.linspace(0.0, 2.0, 41)
    hose = np.column_stack([x0 - s, np.full(41, y0)])
    robots = np.array([[*hose[0], 0.0], [*hose[20], 0.0], [*hose[40], 0.0]])
    return HoseState(0.0, robots, hose)


CAM = OverheadCamera()


def test_task_area_in_view_with_margin_and_transport_along_u():
    corners = np.array([[-1.2, -0.6], [-1.2, 0.6], [2.1, -0.6], [2.1, 0.6]])
    uv = CAM.floor_to_image(corners)
    assert np.all(uv[:, 0] >= 40) and np.all(uv[:, 0] <= CAM.width - 40)
    assert np.all(uv[:, 1] >= 40) and np.all(uv[:, 1] <= CAM.height - 40)
    # Transport direction (+x) runs left to right along the image's horizontal.
    line = CAM.floor_to_image(np.array([[-1.0, 0.0], [1.8, 0.0]]))
    assert line[1, 0] > line[0, 0] + 300
    assert abs(line[1, 1] - line[0, 1]) < 1e-6
    # Optical axis meets the floor at the target, 60° below the horizontal, 2.5 m up.
    centre = CAM.floor_to_image(np.array([CAM.target_xy]))[0]
    assert np.allclose(centre, [(CAM.width - 1) / 2, (CAM.height - 1) / 2], atol=1e-9)
    c = CAM.centre
    assert c[2] == pytest.approx(2.5)
    assert np.degrees(np.arctan2(c[2], CAM.target_xy[1] - c[1])) == pytest.approx(60.0)


def test_homography_round_trip_and_agrees_with_project():
    rng = np.random.default_rng(0)
    xy = np.column_stack([rng.uniform(-1.2, 2.1, 50), rng.uniform(-0.6, 0.6, 50)])
    uv = CAM.project(np.column_stack([xy, np.zeros(50)]))
    h = CAM.floor_homography()
    back = np.column_stack([uv, np.ones(50)]) @ h.T
    assert np.allclose(back[:, :2] / back[:, 2:], xy, atol=1e-9)
    assert np.allclose(CAM.image_to_floor(uv), xy, atol=1e-9)
    assert np.allclose(CAM.floor_to_image(xy), uv, atol=1e-9)
    # Planes above the floor: the roof of a robot.
    pts = np.column_stack([xy, np.full(50, 0.1)])
    assert np.allclose(CAM.image_to_floor(CAM.project(pts), z=0.1), xy, atol=1e-9)
    # A raised point maps to the floor farther from the camera's foot (the ray goes on).
    assert np.all(CAM.image_to_floor(CAM.project(pts))[:, 1] > xy[:, 1])


def test_project_hand_case_and_errors():
    # The optical centre's forward axis: a point 1 m ahead projects to the principal point.
    t = np.radians(60.0)
    ahead = CAM.centre + np.array([0.0, np.cos(t), -np.sin(t)])
    assert np.allclose(CAM.project(ahead[None]), [[319.5, 239.5]])
    # 0.1 m to the right (+x) at 1 m depth is 42 px to the right.
    assert CAM.project((ahead + np.array([0.1, 0.0, 0.0]))[None])[0, 0] == pytest.approx(
        319.5 + 42.0
    )
    with pytest.raises(InputError, match="behind"):
        CAM.project((CAM.centre - [0, 1, 0])[None])
    with pytest.raises(InputError, match="points_world"):
        CAM.project(np.zeros((4, 2)))
    with pytest.raises(ConfigError, match="tilt_deg"):
        OverheadCamera(tilt_deg=120.0)


def test_robot_corners_and_hose_heights():
    corners = robot_corners(np.array([[1.0, 2.0, np.pi / 2]]))[0]
    assert np.allclose(corners[:4, 2], 0.0) and np.allclose(corners[4:, 2], 0.10)
    # Rotated by 90°: length (15 cm) along y, width (14 cm) along x.
    assert np.ptp(corners[:, 1]) == pytest.approx(0.15)
    assert np.ptp(corners[:, 0]) == pytest.approx(0.14)
    st = straight_state()
    z = hose_heights(st)
    assert z[0] == pytest.approx(z[20]) and z[0] > 0.10  # on the casters
    assert z[10] == pytest.approx(0.005)  # on the floor mid-segment (hose radius)


def test_render_deterministic_per_seed_and_blue_where_robots_are():
    st = straight_state()
    a = render(st, rng=3)
    b = render(st, rng=3)
    c = render(st, rng=4)
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    for x, y, _ in st.robots:
        u, v = np.round(CAM.project(np.array([[x + 0.04, y - 0.04, 0.10]]))[0]).astype(int)
        r, g, bl = a[v, u].astype(int)
        assert bl > r + 60 and bl > g + 60, (u, v, a[v, u])
    # Away from the robots the floor is bright and yellowish (r >= g > b).
    u, v = np.round(CAM.project(np.array([[1.8, -0.5, 0.0]]))[0]).astype(int)
    patch = a[v - 3 : v + 3, u - 3 : u + 3].reshape(-1, 3).mean(axis=0)
    assert patch.min() > 150 and patch[0] >= patch[1] > patch[2]
    # The hose mid-segment is dark.
    u, v = np.round(CAM.project(np.array([[st.hose[10, 0], 0.0, 0.005]]))[0]).astype(int)
    assert a[v - 1 : v + 2, u].max(axis=1).min() < 110


def test_render_has_a_specular_highlight_and_noise():
    st = straight_state(x0=5.0, y0=3.0)  # everything out of view: floor only
    img = render(st, rng=0).astype(float)
    clean = render(st, rng=0, params=RenderParams(noise_sigma=0.0)).astype(float)
    # Near-white highlight somewhere, low saturation there (the white lamp's reflection).
    v, u = np.unravel_index(np.argmax(clean.sum(axis=2)), clean.shape[:2])
    assert clean[v, u].min() > 240
    assert clean[v, u].max() - clean[v, u].min() < 15
    assert (img - clean).std() == pytest.approx(2.5, rel=0.2)


def test_render_input_errors():
    st = straight_state()
    bad = HoseState(0.0, st.robots[:2], st.hose)
    with pytest.raises(InputError, match="state"):
        render(bad)


def test_render_overlay_draws_boxes_and_segments():
    img = np.full((480, 640, 3), 200, np.uint8)
    seg = np.array([[100, 100], [101, 101], [102, 102]])
    perc = Perception(
        boxes=np.array([[10, 10, 30, 30], [50, 50, 70, 70], [np.nan] * 4]),
        centroids=np.zeros((3, 2)),
        segments=[seg, None],
        curvature=np.array([0.27, np.nan]),
        curvature_floor=np.array([0.25, np.nan]),
    )
    out = render_overlay(img, perc, ["lead", "cruise", "stop"])
    assert out is not img and np.array_equal(img, np.full((480, 640, 3), 200, np.uint8))
    assert np.array_equal(out[seg[:, 1], seg[:, 0]], np.tile([255, 0, 0], (3, 1)))
    assert out[10, 20, 1] > out[10, 20, 0]  # green box edge
    assert np.any(out[:50] != 200)  # text drawn
    with pytest.raises(InputError, match="image"):
        render_overlay(img[..., 0], perc)


def test_cached_geometry_hands_out_copies():
    cam = OverheadCamera(tilt_deg=55.0)
    r = cam.rotation
    r[:] = 0.0  # a caller's scribbles must not reach the cache
    np.testing.assert_allclose(cam.rotation @ cam.rotation.T, np.eye(3), atol=1e-12)
    h = cam.plane_homography(0.1)
    h[:] = 0.0
    np.testing.assert_array_equal(cam.plane_homography(0.1)[2, 2], 1.0)
    uv = cam.floor_to_image(np.array([[0.3, 0.2]]), z=0.1)
    np.testing.assert_allclose(cam.image_to_floor(uv, z=0.1), [[0.3, 0.2]], atol=1e-9)
    # an equal camera shares the numbers, another tilt does not
    assert np.array_equal(OverheadCamera(tilt_deg=55.0).centre, cam.centre)
    assert not np.array_equal(OverheadCamera().centre, cam.centre)
