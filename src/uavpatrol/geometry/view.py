"""The network's view of a camera frame: where it lies in the frame, in pixels.

The authors resize a frame to 400x225 and keep the bottom, horizontally centred
400x100 band; the network therefore sees the full width of the frame and the
bottom 100/225 of its height. In flight that band sits on the bottom edge of the
frame. In a training image cut from observation footage the band's bottom edge
lies one navigator-box height above the navigator, so that the navigator is not
in the picture and the road ahead of them is.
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


def flight_view(frame_width_px: int, frame_height_px: int) -> ViewRect:
    """The band the network sees in flight: full width, bottom 100/225 of the frame."""
    height = view_height_px(frame_height_px)
    return ViewRect(0, frame_height_px - height, frame_width_px, height)


def view_ahead_of_navigator(
    frame_width_px: int, frame_height_px: int, navigator_centre_row_px: float, navigator_box_height_px: float
) -> ViewRect:
    """The training band ahead of a navigator: bottom edge one box height above its centre.

    The band may extend outside the frame (check :meth:`ViewRect.inside`).
    """
    height = view_height_px(frame_height_px)
    bottom_edge = int(round(navigator_centre_row_px - navigator_box_height_px))
    return ViewRect(0, bottom_edge - height, frame_width_px, height)
