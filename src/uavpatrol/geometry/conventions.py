"""The one convention for every angle and offset in uavpatrol.

Every stage (simulator truth, auto-labels, network outputs, controller, links,
reports) uses the definitions below; nothing else in the code base defines a sign.

World frame
    East-North-Up, metres. ``x`` east, ``y`` north, ``z`` up; the ground is ``z = 0``.
Heading / yaw
    ``yaw_rad``: the direction the drone (or navigator) faces, radians,
    counter-clockwise from world +x (east), wrapped to ``[-pi, pi)``.
Yaw rate
    rad/s, positive = counter-clockwise seen from above = turning LEFT.
Body-frame velocity
    ``forward_mps`` along the heading, ``right_mps`` to the right of it
    (positive = moving RIGHT).
Image frame
    pixels, ``u`` to the right, ``v`` down, the centre of pixel (col, row) at
    ``(col, row)`` (OpenCV's convention). Image "up" is ``-v``.
Direction (labels, network, controller)
    A normalised angle in ``[-1, 1]``: ``direction * 90 deg`` is the angle of a
    movement in the image measured from image-up, positive = to the LEFT
    (counter-clockwise on the screen). ``+1`` = 90 deg left, ``-1`` = 90 deg right.
    Movements pointing backwards (more than 90 deg from image-up) saturate at +-1.
Translation (labels, network, controller)
    A normalised horizontal offset in ``[-1, 1]`` of the road (the navigator's path)
    from the image's vertical centre line, measured on the bottom row of the
    network's view: ``0`` = centred, positive = the road lies to the RIGHT (the drone
    must move right), ``+-1`` = the image's right / left edge.

Because a left turn of the road appears as a positive direction and a
counter-clockwise yaw rate is positive, the controller commands
``yaw_rate = +k * direction`` and ``right_mps = +k * translation`` with no sign flips.
"""

from __future__ import annotations

import math

import numpy as np

DIRECTION_FULL_SCALE_RAD = math.pi / 2
"""The angle [rad] that a direction of 1.0 stands for."""


def wrap_angle_rad(angle_rad):
    """Wrap an angle (scalar or array) [rad] to ``[-pi, pi)``."""
    return (np.asarray(angle_rad) + math.pi) % (2 * math.pi) - math.pi


def direction_from_angle(angle_rad):
    """Normalised direction in ``[-1, 1]`` from an angle [rad] left of image-up."""
    return np.clip(np.asarray(angle_rad) / DIRECTION_FULL_SCALE_RAD, -1.0, 1.0)


def angle_from_direction(direction):
    """Angle [rad] left of image-up from a normalised direction."""
    return np.asarray(direction) * DIRECTION_FULL_SCALE_RAD


def image_angle_rad(dx_px, dy_px):
    """Angle [rad] of an image displacement, counter-clockwise from image-up.

    ``(dx_px, dy_px)`` is in image pixels (``dy`` positive = down). Result in
    ``[-pi, pi)``: 0 for straight up, +pi/2 for a move to the left.
    """
    return wrap_angle_rad(np.arctan2(-np.asarray(dx_px, float), -np.asarray(dy_px, float)))


def direction_from_displacement(dx_px, dy_px):
    """Direction label of an image displacement (pixels), saturating at +-1."""
    return direction_from_angle(image_angle_rad(dx_px, dy_px))


def translation_from_column(column_px, image_width_px):
    """Normalised translation of an image column: 0 at the centre, +1 at the right edge.

    Not clipped; use :func:`translation_label` for a label.
    """
    centre = (image_width_px - 1) / 2.0
    return (np.asarray(column_px, float) - centre) / (image_width_px / 2.0)


def column_from_translation(translation, image_width_px):
    """Inverse of :func:`translation_from_column` [px]."""
    centre = (image_width_px - 1) / 2.0
    return centre + np.asarray(translation, float) * (image_width_px / 2.0)


def translation_label(start_px, end_px, row_px, image_width_px):
    """Translation label of a walk seen in one image.

    The line through the navigator's centre ``start_px = (u, v)`` and its next
    position ``end_px`` (both in the same image) is intersected with the image row
    ``row_px`` (the bottom row of the network's view); the column of that
    intersection, normalised by :func:`translation_from_column`, clipped to
    ``[-1, 1]``. A walk parallel to the row (no vertical motion) gives the side the
    walk heads to, saturated.
    """
    (u0, v0), (u1, v1) = start_px, end_px
    du, dv = u1 - u0, v1 - v0
    if abs(dv) < 1e-12:
        if abs(du) < 1e-12:
            return float(np.clip(translation_from_column(u0, image_width_px), -1, 1))
        return 1.0 if du > 0 else -1.0
    column = u0 + du * (row_px - v0) / dv
    return float(np.clip(translation_from_column(column, image_width_px), -1.0, 1.0))


def heading_error_rad(road_heading_rad, drone_yaw_rad):
    """Smallest unsigned angle [rad] between a drone heading and a road heading.

    A road can be flown both ways, so the error is taken modulo pi: the result
    lies in ``[0, pi/2]``.
    """
    diff = np.abs(wrap_angle_rad(np.asarray(road_heading_rad) - np.asarray(drone_yaw_rad)))
    return np.minimum(diff, math.pi - diff)


def body_to_world_velocity(forward_mps, right_mps, yaw_rad):
    """World (east, north) velocity [m/s] of a body-frame velocity at heading ``yaw_rad``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return forward_mps * c + right_mps * s, forward_mps * s - right_mps * c


def world_to_body_velocity(east_mps, north_mps, yaw_rad):
    """Body (forward, right) velocity [m/s] of a world velocity at heading ``yaw_rad``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return east_mps * c + north_mps * s, east_mps * s - north_mps * c
