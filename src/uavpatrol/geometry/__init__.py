"""Pure geometry: the angle/offset conventions, the camera over flat ground, homographies."""
