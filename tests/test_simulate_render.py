"""The column ray caster of cinav.simulate.render: projection, occlusion, light, twins."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cinav.errors import ConfigError, InputError
from cinav.simulate import render as render_mod
from cinav.simulate.building import Building, floor1, floor3
from cinav.simulate.render import HAVE_NUMBA, Camera, Lighting, Scene, sun_intervals

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed (cinav[fast])")

FLAT = Lighting(noise_sigma=0, blur=False, distance_falloff=0, floor_sheen=0, facing_min=1.0)
CAM = Camera(forward_m=0.0)


def _plain(value: float) -> np.ndarray:
    return np.full((4, 4), value, np.float32)


def _scene(*, wall_x: float = 6.0, box: bool = False, lighting: Lighting = FLAT) -> Scene:
    """A wall across the view at x = wall_x (reflectance 0.8), optionally a box in front."""
    b = Building("test", ceiling_height_m=2.5)
    b.add_texture("wall", _plain(0.8), 1.0, 2.5)
    b.add_texture("box", _plain(0.3), 1.0, 1.0)
    b.add_texture("floor", _plain(0.05), 1.0, 1.0)
    b.add_texture("ceiling", _plain(0.1), 1.0, 1.0)
    b.wall((wall_x, -10.0), (wall_x, 10.0), "wall")
    if box:
        b.box(2.0, -0.3, 2.4, 0.3, 0.8, "box")
    b.floor_zone(-1, -11, wall_x + 1, 11, "floor")
    b.ceiling_zone(-1, -11, wall_x + 1, 11, "ceiling")
    return Scene(b, CAM, lighting)


def _level(scene: Scene, reflectance: float) -> int:
    """The grey level a surface of ``reflectance`` gets under FLAT lighting."""
    lut = render_mod._response_lut(1.0)
    return int(np.floor(lut[int(reflectance * render_mod.LUT_PER_UNIT)] + 0.5))


def test_frame_shape_dtype_and_anamorphic_pixels():
    img = Scene(floor3()).render((5.0, -3.0, -math.pi / 2))
    assert img.shape == (242, 628) and img.dtype == np.uint8
    assert 40 < img.mean() < 220 and img.std() > 10
    cam = Camera()
    # 628 columns over 48.8°, 242 rows over 37.6°: a pixel is ~2× wider than tall in the scene
    assert cam.fx / cam.fy == pytest.approx(1.948, abs=0.01)


def test_wall_ahead_is_taller_when_nearer_and_projects_exactly():
    heights = {}
    for d in (3.0, 6.0, 12.0):
        scene = _scene(wall_x=d)
        img = scene.render((0.0, 0.0, 0.0), backend="numpy")
        col = img[:, 314]
        wall = np.flatnonzero(col == _level(scene, 0.8))
        heights[d] = len(wall)
        # bottom edge at cy + fy·h/d, top edge at cy − fy·(H − h)/d (clipped to the image)
        bottom = CAM.cy + CAM.fy * CAM.height_m / d
        top = max(0.0, CAM.cy - CAM.fy * (2.5 - CAM.height_m) / d)
        assert wall[-1] + 1 == pytest.approx(bottom, abs=1.0)
        assert wall[0] == pytest.approx(top, abs=1.0)
        assert len(wall) == wall[-1] - wall[0] + 1  # one contiguous run
    assert heights[3.0] > heights[6.0] > heights[12.0]
    assert heights[6.0] == pytest.approx(2 * heights[12.0], abs=2)


def test_box_hides_the_lower_part_of_the_wall_behind_it():
    scene = _scene(wall_x=6.0, box=True)
    img = scene.render((0.0, 0.0, 0.0), backend="numpy")
    wall, box = _level(scene, 0.8), _level(scene, 0.3)
    box_top = CAM.cy - CAM.fy * (0.8 - CAM.height_m) / 2.0  # the box's front face at 2 m
    wall_bottom = CAM.cy + CAM.fy * CAM.height_m / 6.0
    mid = round((box_top + wall_bottom) / 2)
    assert img[mid, 314] == box  # the box in front of the wall
    assert img[mid, 40] == wall  # beside the box the wall is visible at that row
    assert img[int(box_top) - 5, 314] == wall  # above the box: the wall behind it
    assert img[int(wall_bottom) + 5, 40] != wall  # below the wall's foot: floor


@needs_numba
@pytest.mark.parametrize(
    ("floor", "pose", "lighting"),
    [
        (3, (5.0, -1.0, -math.pi / 2), Lighting()),
        (3, (5.0, -17.5, math.pi), Lighting()),
        (3, (1.2, 2.5, 0.3), Lighting(blur=False, noise_sigma=0)),
        (1, (12.5, 7.0, math.pi), Lighting(sun_intensity=2.0, sun_azimuth_deg=235)),
        (1, (19.6, 10.0, -2.0), Lighting(sun_intensity=2.5, sun_elevation_deg=15, gamma=1.4)),
    ],
)
def test_numba_and_numpy_twins_agree(floor, pose, lighting):
    scene = Scene(floor3() if floor == 3 else floor1(), lighting=lighting)
    a = scene.render(pose, backend="numba", noise_seed=11, sun_scale=0.9)
    b = scene.render(pose, backend="numpy", noise_seed=11, sun_scale=0.9)
    diff = np.abs(a.astype(int) - b.astype(int))
    assert diff.max() <= 1
    assert (diff > 0).mean() < 1e-3


def test_auto_backend_falls_back_to_numpy(monkeypatch):
    scene = _scene()
    expected = scene.render((0.0, 0.0, 0.0), backend="numpy")
    monkeypatch.setattr(render_mod, "HAVE_NUMBA", False)
    monkeypatch.setattr(
        render_mod.K, "render_numba", lambda *a, **k: pytest.fail("numba kernel called")
    )
    assert np.array_equal(scene.render((0.0, 0.0, 0.0)), expected)
    with pytest.raises(ConfigError, match="cinav\\[fast\\]"):
        scene.render((0.0, 0.0, 0.0), backend="numba")


def test_noise_is_seeded_per_frame():
    scene = Scene(floor3(), lighting=Lighting(noise_sigma=3.0))
    pose = (5.0, -5.0, -math.pi / 2)
    a = scene.render(pose, noise_seed=1, backend="numpy")
    b = scene.render(pose, noise_seed=1, backend="numpy")
    c = scene.render(pose, noise_seed=2, backend="numpy")
    assert np.array_equal(a, b)
    d = a.astype(float) - c.astype(float)
    assert 2.0 < d.std() < 6.0  # two independent noises of σ = 3: σ_diff ≈ 4.2


def test_sun_through_a_window_lights_the_heights_geometry_predicts():
    # a room x in [0, 10], y in [0, 6]; a window in the south wall (y = 0) over x in [4, 6],
    # glass between 0.5 and 2.0 m; a 1 m high box that shades part of the floor
    b = Building("sunny", ceiling_height_m=3.0)
    b.add_texture("w", _plain(0.7), 1.0, 3.0)
    b.add_texture("g", _plain(2.0), 1.0, 1.0)
    b.feature_wall((0, 0), (10, 0), "w", windows=[(5.0, 2.0, 0.5, 2.0, "g")])
    b.walls([(10, 0), (10, 6), (0, 6), (0, 0)], "w")
    b.box(4.8, 3.0, 5.2, 3.4, 1.0, "w")
    el = 10.0
    t = math.tan(math.radians(el))
    pts = np.array([[5.0, 1.0], [5.0, 2.0], [8.0, 1.0], [5.0, 3.6]])
    lo, hi = sun_intervals(b, pts, azimuth_deg=270.0, elevation_deg=el)
    # straight south of (5, 1) the window is 1 m away: lit for z in [0.5 − t, 2.0 − t)
    assert lo[0] == pytest.approx(0.5 - 1 * t) and hi[0] == pytest.approx(2.0 - 1 * t)
    assert lo[1] == pytest.approx(0.5 - 2 * t) and hi[1] == pytest.approx(2.0 - 2 * t)
    assert not lo[2] < hi[2]  # (8, 1) looks south at the plain wall: never sunlit
    # behind the box (0.2 m away, top 1 m): shadowed below 1 − 0.2·t
    assert lo[3] == pytest.approx(1.0 - 0.2 * t)
    assert hi[3] == pytest.approx(2.0 - 3.6 * t)


def test_sunny_scene_has_bright_patches_and_shadows():
    dim = Scene(floor1(), lighting=Lighting(noise_sigma=0, ambient=0.7))
    sun = {"sun_intensity": 2.5, "sun_elevation_deg": 15, "sun_azimuth_deg": 235}
    sunny = Scene(floor1(), lighting=Lighting(noise_sigma=0, ambient=0.7, **sun))
    pose = (12.5, 7.0, math.pi)
    a = dim.render(pose).astype(float)
    b = sunny.render(pose).astype(float)
    floor = slice(150, 242)
    assert (b[floor] - a[floor]).max() > 50  # sun patches
    assert np.abs(b[floor] - a[floor]).min() < 2  # and shadows, as dim as without sun
    assert 0.0 < sunny._lmap.mean() < 0.5


def test_bad_arguments():
    scene = _scene()
    with pytest.raises(ConfigError):
        scene.render((0, 0, 0), backend="cuda")
    with pytest.raises(InputError):
        scene.render((0, float("nan"), 0))
    with pytest.raises(InputError):
        scene.render((0, 0, 0), out=np.zeros((10, 10), np.uint8))
    with pytest.raises(ConfigError):
        Lighting(sun_elevation_deg=95)
    with pytest.raises(ConfigError):
        Camera(hfov_deg=0)
    with pytest.raises(InputError):
        Building("x", ceiling_height_m=2.0).wall((0, 0), (1, 0), "missing")
