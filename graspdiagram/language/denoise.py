"""Stationary-noise suppression before recognition (spectral subtraction, power domain).

Whisper tiny mishears commands under steady noise (fans, hum, a noisy microphone) far more
than a person would. The noise of a short command is estimated from the clip itself: per
frequency, the mean power of its quietest frames (the pauses before, between and after the
words); each STFT bin then keeps the power above `over_subtraction` times that estimate,
never less than `floor` (amplitude) of what it had, which keeps the residual noise smooth
(no "musical" tones) and leaves clean audio as it was (digital silence: nothing to subtract).
The settings were chosen on the voice benchmark's development set (other voices, names and
phrasings than the reported set; `graspdiagram bench voice --set dev [--no-denoise]`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DenoiseConfig:
    enabled: bool = True
    frame: int = 512  # samples per STFT frame (32 ms at 16 kHz)
    hop: int = 128
    quiet_fraction: float = 0.2  # the quietest frames that the noise is estimated from
    over_subtraction: float = 3.0
    floor: float = 0.1  # least amplitude gain of a bin (-20 dB)


def suppress_stationary_noise(samples: np.ndarray, config: DenoiseConfig = DenoiseConfig()) -> np.ndarray:
    """The clip with its steady background noise attenuated; same length, float32."""
    x = np.asarray(samples, np.float64)
    n, hop = config.frame, config.hop
    if not config.enabled or len(x) < 4 * n:
        return np.asarray(samples, np.float32)
    window = np.hanning(n + 1)[:-1]
    padded = np.pad(x, (n // 2, n // 2 + n))
    frames = np.lib.stride_tricks.sliding_window_view(padded, n)[::hop]
    spectrum = np.fft.rfft(frames * window, axis=1)
    power = np.abs(spectrum) ** 2
    quiet = np.argsort(power.sum(axis=1))[: max(1, int(len(power) * config.quiet_fraction))]
    noise = power[quiet].mean(axis=0)
    gain = np.sqrt(np.maximum(1.0 - config.over_subtraction * noise / np.maximum(power, 1e-20), config.floor ** 2))
    # Overlap-add of the windowed frames, normalised by the summed squared window.
    out_frames = np.fft.irfft(spectrum * gain, n=n, axis=1) * window
    length = hop * (len(out_frames) - 1) + n
    out, norm = np.zeros(length), np.zeros(length)
    for k in range(n // hop):  # frames k, k + n/hop, ... do not overlap: one vector add each
        chunk = out_frames[k:: n // hop]
        starts = (np.arange(len(chunk)) * (n // hop) + k) * hop
        idx = (starts[:, None] + np.arange(n)).ravel()
        out[idx] += chunk.ravel()
        norm[idx] += np.tile(window ** 2, len(chunk))
    y = out[n // 2: n // 2 + len(x)] / np.maximum(norm[n // 2: n // 2 + len(x)], 1e-8)
    return y.astype(np.float32)
