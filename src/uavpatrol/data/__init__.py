"""Labeled recordings on disk, the one preprocessing function, augmentations, splits."""
