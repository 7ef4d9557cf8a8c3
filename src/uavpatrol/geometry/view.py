"""The network's view of a camera frame: where it lies in the frame, in pixels.

The authors resize a frame to 400x225 and keep a 400x100 band: the network sees
the full width of the frame and 100/225 of its height. In a training image cut from
observation footage the band's bottom edge lies one navigator-box height above the
navigator, so that the navigator is not in the picture and the road ahead of them
is; the labels (direction and translation) describe the road at that bottom edge.

In flight the drone takes the navigator's place, so the band's bottom edge lies on
the drone's own ground point (its nadir): the network then sees the road ahead of
the drone and its labels describe the road under it. For a camera looking straight
down the nadir is the frame's centre row (``NADIR_ROW_FRACTION``). When the nadir
lies below the frame (a gimbal tilted far forward, the authors' set-up) the band
sits on the bottom edge of the frame. (Until 2026-12 the band always sat on the
bottom edge: with a downward camera that is the road 2-24 m *behind* the drone at
60 m, so the drone saw a crossing only once it had passed it.)
"""

from __future__ import annotations

from dataclasses import dataclass

NETWORK_INPUT_WIDTH_PX = 400
NETWORK_INPUT_HEIGHT_PX = 100
RESIZED_FRAME_HEIGHT_PX = 225
VIEW_HEIGHT_FRACTION = NETWORK_INPUT_HEIGHT_PX / RESIZED_FRAME_HEIGHT_PX
"""Height of the view over the frame height (100/225)."""


@dataclass(frozen=True)
class ViewRect:
    """A rectangle in frame pixels: columns ``[x0, x0 + width)``, rows ``[y0, y0 + height)``."""

    x0: int
    y0: int
    width: int
    height: int

    @property
    def bottom_row(self) -> int:
        """The last row inside the rectangle."""
        return self.y0 + self.height - 1

    def inside(self, frame_width_px: int, frame_height_px: int) -> bool:
        return (
            self.x0 >= 0 and self.y0 >= 0
            and self.x0 + self.width <= frame_width_px
            and self.y0 + self.height <= frame_height_px
        )


def view_height_px(frame_height_px: int) -> int:
    return max(1, round(frame_height_px * VIEW_HEIGHT_FRACTION))


NADIR_ROW_FRACTION = 0.5
"""Row of the drone's ground point over the frame height for a camera looking straight down."""


def flight_view(frame_width_px: int, frame_height_px: int, nadir_row_fraction: float = NADIR_ROW_FRACTION) -> ViewRect:
    """The band the network sees in flight: full width, 100/225 of the frame's height,
    bottom edge on the drone's ground point (``nadir_row_fraction`` of the height down
    from the top), moved inside the frame when that point lies too high or below it."""
    if not nadir_row_fraction >= 0.0:
        raise ValueError(f"nadir_row_fraction must be >= 0, got {nadir_row_fraction}")
    height = view_height_px(frame_height_px)
    bottom_edge = min(frame_height_px, max(height, int(round(frame_height_px * nadir_row_fraction))))
    return ViewRect(0, bottom_edge - height, frame_width_px, height)


def view_ahead_of_navigator(
    frame_width_px: int, frame_height_px: int, navigator_centre_row_px: float, navigator_box_height_px: float
) -> ViewRect:
    """The training band ahead of a navigator: bottom edge one box height above its centre.

    The band may extend outside the frame (check :meth:`ViewRect.inside`).
    """
    height = view_height_px(frame_height_px)
    bottom_edge = int(round(navigator_centre_row_px - navigator_box_height_px))
    return ViewRect(0, bottom_edge - height, frame_width_px, height)
