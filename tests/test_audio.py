"""Audio input: any rate / channel count -> 16 kHz mono float32, and clear errors for bad audio."""

from __future__ import annotations

import builtins

import numpy as np
import pytest
import soundfile

from graspdiagram.errors import AudioError
from graspdiagram.language import audio
from graspdiagram.language.audio import TARGET_RATE, from_array, load_audio, resample


def speechlike(rate: int, seconds: float = 1.5, channels: int = 1) -> np.ndarray:
    """Voiced 'syllables': harmonics of 150 Hz switched on and off 4 times a second."""
    t = np.arange(int(rate * seconds)) / rate
    voice = sum(np.sin(2 * np.pi * 150 * k * t) / k for k in range(1, 6))
    envelope = (np.sin(2 * np.pi * 4 * t) > 0).astype(float)
    x = 0.3 * voice * envelope / np.max(np.abs(voice))
    return np.stack([x * (1 - 0.2 * c) for c in range(channels)], axis=1) if channels > 1 else x


def dominant_frequency(x: np.ndarray, rate: int) -> float:
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    return float(np.fft.rfftfreq(len(x), 1 / rate)[np.argmax(spectrum)])


@pytest.mark.parametrize("rate,channels,subtype,ext", [
    (44100, 2, "PCM_16", "wav"), (8000, 1, "PCM_16", "wav"), (48000, 6, "FLOAT", "wav"),
    (22050, 1, "PCM_24", "flac"), (16000, 2, "PCM_16", "flac"), (96000, 1, "PCM_32", "wav"),
])
def test_files_of_any_rate_and_channels_become_16k_mono(tmp_path, rate, channels, subtype, ext):
    path = tmp_path / f"clip.{ext}"
    soundfile.write(path, speechlike(rate, 1.5, channels), rate, subtype=subtype)
    clip = load_audio(path)
    assert clip.rate == TARGET_RATE and clip.samples.dtype == np.float32 and clip.samples.ndim == 1
    assert abs(clip.seconds - 1.5) < 0.01
    assert np.max(np.abs(clip.samples)) <= 1.0
    assert clip.source == str(path)


def test_resampling_keeps_the_pitch_and_removes_what_cannot_be_kept():
    rate = 44100
    t = np.arange(rate) / rate
    tone = np.sin(2 * np.pi * 1000 * t)
    out = resample(tone, rate)
    assert len(out) == TARGET_RATE
    assert abs(dominant_frequency(out, TARGET_RATE) - 1000) < 2
    # 12 kHz is above the new Nyquist frequency: it must be filtered, not folded to 4 kHz.
    alias = resample(np.sin(2 * np.pi * 12000 * t), rate)
    assert np.sqrt(np.mean(alias ** 2)) < 0.01


def test_arrays_int_and_channel_layouts():
    x = speechlike(16000, 1.0)
    as_int16 = (x * 32767).astype(np.int16)
    clip = from_array(as_int16, 16000)
    np.testing.assert_allclose(clip.samples, x, atol=1e-4)
    stereo = np.stack([x, x], axis=1)
    np.testing.assert_allclose(from_array(stereo, 16000).samples, x, atol=1e-6)
    np.testing.assert_allclose(from_array(stereo.T, 16000).samples, x, atol=1e-6)  # channels first
    unsigned = ((x + 1) * 127.5).astype(np.uint8)
    assert np.max(np.abs(from_array(unsigned, 16000).samples - x)) < 0.02
    loud = from_array(x * 20000.0, 16000)  # floats on an integer scale
    assert np.max(np.abs(loud.samples)) == pytest.approx(1.0)
    assert from_array(x, 16000, sequence=7).sequence == 7


def test_empty_file(tmp_path):
    path = tmp_path / "empty.wav"
    path.write_bytes(b"")
    with pytest.raises(AudioError, match="is empty") as err:
        load_audio(path)
    assert err.value.fix


def test_missing_file(tmp_path):
    with pytest.raises(AudioError, match="does not exist"):
        load_audio(tmp_path / "nope.wav")


def test_non_audio_file(tmp_path):
    path = tmp_path / "notes.wav"
    path.write_text("this is not audio\n" * 100)
    with pytest.raises(AudioError, match="not an audio file"):
        load_audio(path)
    png = tmp_path / "picture.flac"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(500))
    with pytest.raises(AudioError, match="not an audio file"):
        load_audio(png)


def test_truncated_wav(tmp_path):
    path = tmp_path / "full.wav"
    soundfile.write(path, speechlike(22050, 2.0), 22050, subtype="PCM_16")
    data = path.read_bytes()
    cut = tmp_path / "cut.wav"
    cut.write_bytes(data[: len(data) // 3])
    with pytest.raises(AudioError, match="truncated") as err:
        load_audio(cut)
    assert str(cut) in err.value.problem
    load_audio(path)  # the complete file is fine


def test_streamed_wav_with_placeholder_size_is_accepted(tmp_path):
    path = tmp_path / "streamed.wav"
    soundfile.write(path, speechlike(16000, 1.0), 16000, subtype="PCM_16")
    data = bytearray(path.read_bytes())
    at = data.index(b"data")
    data[at + 4: at + 8] = (0xFFFFFFFF).to_bytes(4, "little")  # what a pipe writer leaves
    path.write_bytes(bytes(data))
    assert abs(load_audio(path).seconds - 1.0) < 0.01


def test_truncated_flac(tmp_path):
    path = tmp_path / "full.flac"
    soundfile.write(path, np.random.default_rng(0).normal(0, 0.1, 48000) * np.repeat([1, 0.01], 24000),
                    16000)
    cut = tmp_path / "cut.flac"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(AudioError, match="damaged or truncated"):
        load_audio(cut)


def test_silence_and_steady_sounds(tmp_path):
    with pytest.raises(AudioError, match="silent"):
        from_array(np.zeros(32000), 16000)
    with pytest.raises(AudioError, match="silent"):
        from_array(1e-5 * np.random.default_rng(0).normal(size=32000), 16000)
    with pytest.raises(AudioError, match="no speech"):
        from_array(0.1 * np.random.default_rng(1).normal(size=32000), 16000)  # hiss only
    t = np.arange(32000) / 16000
    with pytest.raises(AudioError, match="no speech"):
        from_array(0.3 * np.sin(2 * np.pi * 50 * t), 16000)  # mains hum
    path = tmp_path / "silence.wav"
    soundfile.write(path, np.zeros(16000 * 2), 16000)
    with pytest.raises(AudioError, match="silent"):
        load_audio(path)
    # Speech under noise at 5 dB SNR still counts as speech.
    x = speechlike(16000, 2.0)
    noisy = x + np.random.default_rng(2).normal(0, np.sqrt(np.mean(x ** 2) / 10 ** 0.5), len(x))
    from_array(noisy, 16000)
    assert from_array(np.zeros(32000), 16000, check=None).seconds == 2.0  # check can be skipped


def test_bad_arrays():
    with pytest.raises(AudioError, match="too short"):
        from_array(speechlike(16000, 0.05), 16000)
    with pytest.raises(AudioError, match="no samples"):
        from_array(np.zeros(0), 16000)
    with pytest.raises(AudioError, match="NaN"):
        from_array(np.full(16000, np.nan), 16000)
    with pytest.raises(AudioError, match="not positive"):
        from_array(speechlike(16000), 0)
    with pytest.raises(AudioError, match="not audio"):
        from_array(np.array(["a", "b"]), 16000)
    with pytest.raises(AudioError, match="not a clip"):
        from_array(np.zeros((2, 2, 2)), 16000)


def test_microphone_without_portaudio_is_a_clear_error(monkeypatch):
    real_import = builtins.__import__

    def no_sounddevice(name, *args, **kwargs):
        if name == "sounddevice":
            raise OSError("PortAudio library not found")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_sounddevice)
    with pytest.raises(AudioError, match="no microphone support") as err:
        audio.record_microphone(1.0)
    assert "portaudio" in err.value.fix.lower()


def test_microphone_without_input_device_is_a_clear_error(monkeypatch):
    import sys
    import types

    fake = types.ModuleType("sounddevice")

    class PortAudioError(Exception):
        pass

    def query_devices(device=None, kind=None):
        raise ValueError("No input device matching ''")

    fake.PortAudioError = PortAudioError
    fake.query_devices = query_devices
    monkeypatch.setitem(sys.modules, "sounddevice", fake)
    with pytest.raises(AudioError, match="no audio input device"):
        audio.record_microphone(1.0)


def test_microphone_recording_goes_through_the_same_checks(monkeypatch):
    import sys
    import types

    fake = types.ModuleType("sounddevice")
    fake.PortAudioError = RuntimeError
    fake.query_devices = lambda device=None, kind=None: {"name": "fake mic", "default_samplerate": 44100.0}
    fake.rec = lambda frames, samplerate, channels, dtype, device: speechlike(samplerate, frames / samplerate)[:, None].astype(np.float32)
    fake.wait = lambda: None
    monkeypatch.setitem(sys.modules, "sounddevice", fake)
    clip = audio.record_microphone(1.0)
    assert clip.rate == TARGET_RATE and abs(clip.seconds - 1.0) < 0.01 and "fake mic" in clip.source
