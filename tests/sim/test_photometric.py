import math

import numpy as np
import pytest

from uavpatrol.sim.photometric import Episode, Photometric, PhotometricConfig, motion_blur_kernel

W, H = 160, 90
QUIET = dict(exposure_sigma_stops=0.0, colour_cast_sigma=0.0, noise_sigma=0.0, overexposure_chance=0.0,
             blur_chance=0.0, compression_chance=0.0)


def grey(level=100):
    return np.full((H, W, 3), level, np.uint8)


def stream(config, seed, frames=40, image=None):
    effects = Photometric(config, np.random.default_rng(seed), W, H)
    image = grey() if image is None else image
    return [effects.apply(image, 1 / 30) for _ in range(frames)]


def test_disabled_effects_pass_frames_through_and_quiet_ones_change_nothing():
    image = grey()
    assert stream(PhotometricConfig(enabled=False), 0, 1, image)[0] is image
    assert all(np.array_equal(f, image) for f in stream(PhotometricConfig(**QUIET), 0, 5))


def test_same_seed_same_effects_different_seed_different():
    a, b = stream(PhotometricConfig(), 3), stream(PhotometricConfig(), 3)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[-1], stream(PhotometricConfig(), 4)[-1])


def test_overexposure_by_a_stop_doubles_and_clips():
    config = PhotometricConfig(**{**QUIET, "overexposure_chance": 0.999999, "overexposure_stops": 1.0})
    frame = stream(config, 1, 1, grey(100))[0]
    assert np.all(frame == 200)
    assert np.all(stream(config, 1, 1, grey(180))[0] == 255)


def test_exposure_and_colour_cast_drift_slowly():
    config = PhotometricConfig(**{**QUIET, "exposure_sigma_stops": 0.25, "colour_cast_sigma": 0.05})
    means = np.array([f.reshape(-1, 3).mean(axis=0) for f in stream(config, 2, 300)])
    assert np.abs(np.diff(means, axis=0)).max() < 3.0  # smooth from frame to frame
    assert means.max() - means.min() > 3.0  # but it does change
    assert np.abs(means[:, 0] - means[:, 2]).max() > 0.5  # channels differ: a cast


def test_sensor_noise_has_the_configured_sigma():
    config = PhotometricConfig(**{**QUIET, "noise_sigma": 4.0})
    frame = stream(config, 5, 1)[0].astype(float)
    assert frame.mean() == pytest.approx(100.0, abs=0.3)
    assert frame.std() == pytest.approx(4.0, rel=0.1)


def test_motion_blur_kernel_is_a_normalised_line():
    kernel = motion_blur_kernel(7.0, 0.0)
    assert kernel.shape == (7, 7) and kernel.sum() == pytest.approx(1.0)
    assert np.count_nonzero(kernel[3]) >= 6 and kernel[0].sum() == 0.0
    vertical = motion_blur_kernel(7.0, math.pi / 2)
    assert np.count_nonzero(vertical[:, 3]) >= 6


def test_blur_and_compression_episodes_happen_for_about_their_share_of_time():
    # Blur lengths are given at 1920 px width: 90 px there is 3.4-7.5 px in these 160 px frames.
    config = PhotometricConfig(**{**QUIET, "blur_chance": 0.3, "blur_max_px": 90.0, "episode_s": 0.5})
    edge = grey(0)
    edge[:, W // 2:] = 200
    blurred = np.mean([len(np.unique(f[H // 2])) > 2 for f in stream(config, 6, 900, edge)])
    assert 0.05 < blurred < 0.6
    config = PhotometricConfig(**{**QUIET, "compression_chance": 0.3, "episode_s": 0.5})
    texture = np.random.default_rng(0).integers(0, 256, (H, W, 3)).astype(np.uint8)
    compressed = np.mean([not np.array_equal(f, texture) for f in stream(config, 7, 900, texture)])
    assert 0.05 < compressed < 0.6
    episode = Episode(0.3, 0.5, np.random.default_rng(8))
    assert np.mean([episode.step(1 / 30) for _ in range(100_000)]) == pytest.approx(0.3, abs=0.03)
    with pytest.raises(ValueError, match="chances"):
        PhotometricConfig(blur_chance=1.5)
