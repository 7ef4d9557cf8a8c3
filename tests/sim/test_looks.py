"""Domain randomisation of a recording's look: exact colour maths, shadows where they lie, truth untouched."""

import math

import numpy as np
import pytest

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, image_from_ground
from uavpatrol.sim.ground import footprint_m
from uavpatrol.sim.looks import (
    LUMINANCE_BGR, Look, LookConfig, _Polygons, colour_matrix, road_quads_m, shadow_rectangles_m, vignette_gain,
)

PLAIN = dict(greyscale_chance=0.0, saturation=(1.0, 1.0), white_balance_sigma=0.0, shadow_chance=0.0, surface_chance=0.0,
             haze_chance=0.0, vignetting=(0.0, 0.0))
CAMERA = CameraIntrinsics.from_hfov(320, 180, 70.0)


def frame_and_geometry(pose=CameraPose(0.0, 0.0, 60.0, 0.0)):
    rng = np.random.default_rng(1)
    frame = rng.integers(40, 200, (180, 320, 3)).astype(np.uint8)
    h = image_from_ground(CAMERA, pose)
    return frame, h, footprint_m(h, 320, 180)


def test_colour_matrices():
    np.testing.assert_allclose(colour_matrix(False, 1.0, (1, 1, 1)), np.eye(3), atol=1e-7)
    grey = colour_matrix(True, 1.7, (1, 1, 1))
    np.testing.assert_allclose(grey, np.tile(LUMINANCE_BGR, (3, 1)))
    np.testing.assert_allclose(colour_matrix(False, 0.0, (2, 1, 1)) @ [10, 20, 30], [LUMINANCE_BGR @ [20, 20, 30]] * 3,
                               rtol=1e-6)


def test_vignette_is_one_in_the_centre_and_loses_its_strength_in_the_corners():
    gain = vignette_gain(5, 3, 0.4)
    assert gain[1, 2] == pytest.approx(1.0) and gain[0, 0] == pytest.approx(0.6) and gain[2, 4] == pytest.approx(0.6)


def test_a_plain_look_leaves_the_frame_as_it_is():
    frame, h, footprint = frame_and_geometry()
    look = Look(LookConfig(**PLAIN), np.random.default_rng(0), 320, 180, (0.0, 0.0))
    np.testing.assert_array_equal(look.apply(frame, h, footprint), frame)


def test_greyscale_gives_equal_channels():
    frame, h, footprint = frame_and_geometry()
    look = Look(LookConfig(**{**PLAIN, "greyscale_chance": 1.0}), np.random.default_rng(0), 320, 180, (0.0, 0.0))
    out = look.apply(frame, h, footprint).astype(int)
    assert np.all(out[..., 0] == out[..., 1]) and np.all(out[..., 1] == out[..., 2])
    assert abs(out[..., 0].mean() - (frame.astype(float) @ LUMINANCE_BGR).mean()) < 1.0


def test_shadows_darken_the_ground_they_lie_on_and_nothing_else():
    config = LookConfig(**{**PLAIN, "shadow_chance": 1.0, "shadow_darkness": (0.5, 0.5)})
    look = Look(config, np.random.default_rng(0), 320, 180, (0.0, 0.0))
    # a band 10 m wide under the nadir, north-south: across the frame of a camera facing east
    look.shadows_m = np.array([[[-5.0, -60.0], [5.0, -60.0], [5.0, 60.0], [-5.0, 60.0]]])
    look._shadows = _Polygons(look.shadows_m, 1.0)
    frame = np.full((180, 320, 3), 200, np.uint8)
    _, h, footprint = frame_and_geometry()
    out = look.apply(frame, h, footprint)
    assert out[90, 160, 0] == out[90, 10, 0] == out[90, 310, 0] == 100
    assert out[10, 160, 0] == out[170, 160, 0] == 200  # 23 m east and west of the nadir: in the sun


def test_shadows_lie_along_the_sun_and_in_the_area():
    config = LookConfig(shadows_per_hectare=(40.0, 40.0), shadow_area_m=100.0)
    rects = shadow_rectangles_m(np.random.default_rng(2), config, (500.0, -300.0), math.pi / 2)
    assert 20 <= len(rects) <= 65  # Poisson, mean 40
    along = rects[:, 1] - rects[:, 0]
    np.testing.assert_allclose(along[:, 0], 0.0, atol=1e-9)  # the sun's azimuth: north
    assert np.all(np.abs(rects[:, 0, 0] - 500.0) <= 50.0 + 3.0)


def test_looks_are_drawn_from_their_seed_and_refuse_bad_ranges():
    frame, h, footprint = frame_and_geometry(CameraPose(3.0, 4.0, 50.0, 0.7, math.radians(20.0)))
    a = Look(LookConfig(), np.random.default_rng(7), 320, 180, (0.0, 0.0)).apply(frame, h, footprint)
    b = Look(LookConfig(), np.random.default_rng(7), 320, 180, (0.0, 0.0)).apply(frame, h, footprint)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError):
        LookConfig(haze=(0.2, 1.5))
    with pytest.raises(ValueError):
        LookConfig(greyscale_chance=2.0)


def test_a_look_changes_the_pixels_of_footage_and_not_its_truth():
    from uavpatrol.sim.observe import ObservationConfig, footage, truth_row
    from uavpatrol.sim.world import load_world

    world = load_world(7)
    plain = ObservationConfig(frames=3, seed=5, width_px=320, height_px=180)
    looked = ObservationConfig(frames=3, seed=5, width_px=320, height_px=180,
                               look=LookConfig(greyscale_chance=1.0, shadow_chance=1.0))
    a, b = list(footage(world, plain)), list(footage(world, looked))
    assert [truth_row(t) for _, t in a] == [truth_row(t) for _, t in b]
    assert not np.array_equal(a[0][0], b[0][0])
    frame = b[0][0].astype(int)
    assert np.abs(frame[..., 0] - frame[..., 2]).max() <= 40  # grey scene; the camera's colour cast comes after


def north_south_road():
    """One road 10 m wide under the nadir, north-south (across the frame of a camera facing east)."""
    from types import SimpleNamespace

    return SimpleNamespace(roads=[SimpleNamespace(points_m=np.array([[0.0, -60.0], [0.0, 60.0]]), width_m=10.0)])


def test_road_quads_cover_each_segment_with_its_width_and_half_of_it_beyond_the_ends():
    quads = road_quads_m(north_south_road())
    np.testing.assert_allclose(quads, [[[5.0, -65.0], [5.0, 65.0], [-5.0, 65.0], [-5.0, -65.0]]])


@pytest.mark.parametrize("surface, on_road, off_road", [
    ("concrete", 0.3 * 200 + 0.7 * 168, 200),  # blue channel: 30 % of the texture, 70 % of concrete
    ("snow", 0.4 * 200 + 0.6 * 178, 0.2 * 200 + 0.8 * 236),  # the ground under snow as well
])
def test_a_surface_repaints_the_road_and_only_snow_the_ground(surface, on_road, off_road):
    config = LookConfig(**{**PLAIN, "surface_chance": 1.0, "surfaces": (surface,)})
    look = Look(config, np.random.default_rng(0), 320, 180, (0.0, 0.0), north_south_road())
    assert look.surface == surface
    frame = np.full((180, 320, 3), 200, np.uint8)
    _, h, footprint = frame_and_geometry()
    out = look.apply(frame, h, footprint).astype(float)
    assert abs(out[90, 160, 0] - on_road) <= 1.0 and abs(out[90, 10, 0] - on_road) <= 1.0
    assert abs(out[10, 160, 0] - off_road) <= 1.0 and abs(out[170, 160, 0] - off_road) <= 1.0
    assert Look(config, np.random.default_rng(0), 320, 180, (0.0, 0.0)).surface is None  # no roads: no paint


def test_surfaces_are_known_and_cameras_drawn_in_their_ranges():
    from uavpatrol.sim.looks import CameraRanges

    with pytest.raises(ValueError, match="surfaces"):
        LookConfig(surfaces=("lava",))
    draws = [CameraRanges().for_seed(s) for s in range(50)]
    assert draws == [CameraRanges().for_seed(s) for s in range(50)]
    for altitude, pitch, hfov in draws:
        assert 30 <= altitude <= 120 and 0 <= pitch <= 30 and 55 <= hfov <= 90 and altitude == round(altitude)
    assert max(d[0] for d in draws) - min(d[0] for d in draws) > 60
