"""The station's map for a real flight: ``fly --map-image FILE --map-extent W,S,E,N`` (an
offline orthophoto), ``--world roads.osm`` (the roads), or none; half-given options refused."""
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from uavpatrol.cli.fly import station_map
from uavpatrol.errors import UserError


def args(**given):
    return SimpleNamespace(**{"map_image": None, "map_extent": None, "map_gsd": None, "map_tiles": None, **given})


def test_an_orthophoto_over_its_extent_is_the_map(tmp_path):
    image = tmp_path / "ortho.png"
    cv2.imwrite(str(image), np.full((200, 400, 3), 120, np.uint8))
    view = station_map(args(map_image=str(image), map_extent="-100,-50,300,150"), None)
    assert (view.width_px, view.height_px, view.name) == (400, 200, "ortho.png")
    assert view.view()["kind"] == "image"
    # 1 px per metre, north up: world (-100, 150) is the top-left pixel's outer corner, at
    # pixel (-0.5, -0.5) (pixel centres are whole numbers)
    assert view.affine == pytest.approx((1.0, 0.0, 99.5, 0.0, -1.0, 149.5))
    assert station_map(args(), None) is None  # no map: the page draws the track on a grid


@pytest.mark.parametrize("given,message", [
    (dict(map_image="x.png"), "--geo-origin"), (dict(map_extent="0,0,1,1"), "give the image too"),
    (dict(map_image="x.png", map_extent="0,0,1"), "4 comma-separated numbers"),
    (dict(map_image="missing.png", map_extent="0,0,10,10"), "does not exist"),
])
def test_half_given_or_wrong_map_options_are_refused(given, message):
    with pytest.raises(UserError, match=message):
        station_map(args(**given), None)
