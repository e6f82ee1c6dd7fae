"""Stationary-noise suppression: clean audio unchanged, steady noise attenuated, speech kept."""

import numpy as np

from graspdiagram.language.denoise import DenoiseConfig, suppress_stationary_noise

RATE = 16000


def _tone_with_pauses(seconds: float = 2.0) -> np.ndarray:
    """A 440 Hz "word" in the middle second, silence around it."""
    t = np.arange(int(RATE * seconds)) / RATE
    return (0.5 * np.sin(2 * np.pi * 440 * t) * ((t > 0.5) & (t < 1.5))).astype(np.float32)


def test_clean_audio_passes_unchanged():
    clean = _tone_with_pauses()
    out = suppress_stationary_noise(clean)
    assert out.dtype == np.float32 and out.shape == clean.shape
    assert np.max(np.abs(out - clean)) < 1e-6


def test_steady_noise_is_attenuated_and_the_signal_kept():
    clean = _tone_with_pauses()
    noise = np.random.default_rng(0).normal(0, 0.1, clean.shape).astype(np.float32)
    out = suppress_stationary_noise(clean + noise)
    pause, word = slice(0, int(0.45 * RATE)), slice(int(0.6 * RATE), int(1.4 * RATE))
    # the noise in the pauses falls by more than 10 dB ...
    assert 10 * np.log10(np.mean(noise[pause] ** 2) / np.mean(out[pause] ** 2)) > 10
    # ... and the tone stays within 1 dB, closer to the clean signal than the noisy input was
    assert abs(10 * np.log10(np.mean(out[word] ** 2) / np.mean(clean[word] ** 2))) < 1
    assert np.mean((out - clean)[word] ** 2) < 0.5 * np.mean(noise[word] ** 2)


def test_disabled_or_too_short_clips_are_returned_as_they_are():
    noisy = _tone_with_pauses() + np.random.default_rng(1).normal(0, 0.1, 2 * RATE).astype(np.float32)
    assert np.array_equal(suppress_stationary_noise(noisy, DenoiseConfig(enabled=False)), noisy)
    short = noisy[:1000]
    assert np.array_equal(suppress_stationary_noise(short), short)
