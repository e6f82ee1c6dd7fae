"""Audio in: files (WAV, FLAC, OGG...), numpy arrays, or a microphone -> 16 kHz mono float32.

Every source ends in `AudioClip` (samples at 16 kHz, mono, float32 in [-1, 1]), the form the
recognizer and the SpeechRecognizer system take. Bad input raises AudioError naming the
problem: an empty or non-audio file, a truncated WAV, a clip too short, silence, or a
steady sound with no speech in it.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from math import gcd
from pathlib import Path

import numpy as np
import soundfile

from graspdiagram.errors import AudioError

TARGET_RATE = 16_000
MIN_SECONDS = 0.2
MAX_SECONDS = 120.0
MAX_CHANNELS = 16


@dataclass(frozen=True)
class SpeechCheck:
    """Thresholds of the speech-presence check (energy over 30 ms frames).

    A clip is silence when its loudest frame is below `floor_dbfs`; it holds no speech when
    its frame energies barely vary (loud frames within `min_dynamic_db` of quiet ones), as
    with a hum or steady noise. Speech, even under noise, rises and falls by far more.
    """

    frame_seconds: float = 0.03
    floor_dbfs: float = -55.0
    min_dynamic_db: float = 4.0


@dataclass(frozen=True)
class AudioClip:
    """A mono clip; `sequence` numbers clips so a system can tell a new one from the last."""

    samples: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    rate: int = TARGET_RATE
    sequence: int = 0
    source: str = ""

    @property
    def seconds(self) -> float:
        return len(self.samples) / float(self.rate) if self.rate else 0.0


def from_array(samples: np.ndarray, rate: int, *, source: str = "array", sequence: int = 0,
               check: SpeechCheck | None = SpeechCheck()) -> AudioClip:
    """Any numeric array, (n,) or (n, channels) or (channels, n), at any rate -> a 16 kHz clip.

    Integer samples are scaled to [-1, 1]; channels are averaged. `check=None` skips the
    speech-presence check (the clip must still hold samples).
    """
    mono = _to_mono_float(np.asarray(samples), source)
    if not rate or rate <= 0:
        raise AudioError(f"{source}: sample rate {rate} is not positive",
                         "pass the rate the samples were recorded at, in Hz")
    if len(mono) == 0:
        raise AudioError(f"{source} holds no samples", "record or pass a clip with speech in it")
    seconds = len(mono) / float(rate)
    if seconds < MIN_SECONDS:
        raise AudioError(f"{source} is {seconds * 1000:.0f} ms long, too short for a command",
                         f"pass at least {MIN_SECONDS:.1f} s of audio")
    if seconds > MAX_SECONDS:
        raise AudioError(f"{source} is {seconds:.0f} s long; a command is a few seconds",
                         f"trim it to under {MAX_SECONDS:.0f} s around the spoken command")
    audio = resample(mono, int(rate), TARGET_RATE)
    if check is not None:
        check_speech(audio, TARGET_RATE, source, check)
    return AudioClip(samples=audio, rate=TARGET_RATE, sequence=sequence, source=source)


def load_audio(path: str | Path, *, sequence: int = 0,
               check: SpeechCheck | None = SpeechCheck()) -> AudioClip:
    """A sound file (anything libsndfile reads: WAV, FLAC, OGG, AIFF...) -> a 16 kHz clip."""
    path = Path(path).expanduser()
    fix = "pass a WAV or FLAC recording of the spoken command"
    if not path.is_file():
        raise AudioError(f"audio file {path} does not exist", fix)
    if path.stat().st_size == 0:
        raise AudioError(f"audio file {path} is empty (0 bytes)", fix)
    _check_wav_complete(path)
    try:
        samples, rate = soundfile.read(str(path), dtype="float32", always_2d=True)
    except soundfile.LibsndfileError as err:
        if "recognised" in str(err) or "recognized" in str(err):
            raise AudioError(f"{path} is not an audio file that can be read ({err})", fix) from err
        raise AudioError(f"audio file {path} is damaged or truncated ({err})",
                         "record it again or re-export it from your audio editor") from err
    except (RuntimeError, OSError) as err:
        raise AudioError(f"cannot read audio file {path} ({err})", fix) from err
    return from_array(samples, rate, source=str(path), sequence=sequence, check=check)


def _check_wav_complete(path: Path) -> None:
    """A RIFF/WAVE file whose data chunk declares more bytes than the file holds is truncated
    (libsndfile would quietly read the part that is there). Streamed WAVs carry placeholder
    sizes (0, or near 2**31 / 2**32) and are accepted."""
    with open(path, "rb") as f:
        head = f.read(12)
        if len(head) < 12 or head[:4] != b"RIFF" or head[8:12] != b"WAVE":
            return
        size = path.stat().st_size
        offset = 12
        while offset + 8 <= size:
            f.seek(offset)
            chunk_id, chunk_size = struct.unpack("<4sI", f.read(8))
            if chunk_id == b"data":
                placeholder = chunk_size == 0 or chunk_size >= 0x7FFF0000
                available = size - offset - 8
                if not placeholder and chunk_size > available:
                    raise AudioError(
                        f"WAV file {path} is truncated: its header promises {chunk_size} bytes "
                        f"of samples, the file holds {available}",
                        "copy or record the file again (the end of it is missing)",
                    )
                return
            offset += 8 + chunk_size + (chunk_size & 1)
        raise AudioError(f"WAV file {path} has no sample data (no 'data' chunk)",
                         "record or export the file again")


def record_microphone(seconds: float = 3.0, *, device: int | str | None = None,
                      sequence: int = 0, check: SpeechCheck | None = SpeechCheck()) -> AudioClip:
    """Records `seconds` from the default (or given) input device; needs PortAudio."""
    try:  # deferred: optional (microphone only) and needs the PortAudio library
        import sounddevice
    except (ImportError, OSError) as err:
        raise AudioError(
            f"no microphone support here: sounddevice cannot load ({err})",
            "install PortAudio (apt-get install libportaudio2) and sounddevice, or pass an audio file",
        ) from err
    try:
        info = sounddevice.query_devices(device, kind="input")
    except (ValueError, sounddevice.PortAudioError) as err:
        raise AudioError(f"no audio input device found ({err})",
                         "plug in a microphone (see `python -m sounddevice`), or pass an audio file") from err
    rate = int(info["default_samplerate"]) or TARGET_RATE
    try:
        frames = sounddevice.rec(int(seconds * rate), samplerate=rate, channels=1,
                                 dtype="float32", device=device)
        sounddevice.wait()
    except sounddevice.PortAudioError as err:
        raise AudioError(f"recording from {info['name']} failed ({err})",
                         "check the device with `python -m sounddevice`, or pass an audio file") from err
    return from_array(frames, rate, source=f"microphone {info['name']}", sequence=sequence, check=check)


def resample(samples: np.ndarray, rate: int, target: int = TARGET_RATE) -> np.ndarray:
    """Polyphase resampling (anti-aliased) from `rate` to `target` Hz, float32 out."""
    samples = np.asarray(samples, dtype=np.float32)
    if rate == target:
        return samples.copy()
    from scipy.signal import resample_poly  # deferred: seconds to import; 16 kHz clips skip it

    g = gcd(int(rate), int(target))
    return resample_poly(samples, target // g, rate // g).astype(np.float32)


def _to_mono_float(samples: np.ndarray, source: str) -> np.ndarray:
    if samples.dtype.kind not in "iuf":
        raise AudioError(f"{source}: samples of type {samples.dtype} are not audio",
                         "pass a numeric array of samples")
    if samples.ndim == 2:
        # (n, channels) is the soundfile layout; (channels, n) is accepted when obvious.
        if samples.shape[1] > MAX_CHANNELS and samples.shape[0] <= MAX_CHANNELS:
            samples = samples.T
        if samples.shape[1] > MAX_CHANNELS:
            raise AudioError(f"{source}: array of shape {samples.shape} has no channel axis",
                             "pass (n,) or (n, channels) samples")
    elif samples.ndim != 1:
        raise AudioError(f"{source}: array of shape {samples.shape} is not a clip",
                         "pass (n,) or (n, channels) samples")
    if samples.dtype.kind == "i":
        scaled = samples.astype(np.float64) / float(2 ** (8 * samples.dtype.itemsize - 1))
    elif samples.dtype.kind == "u":
        half = float(2 ** (8 * samples.dtype.itemsize - 1))
        scaled = (samples.astype(np.float64) - half) / half
    else:
        scaled = samples.astype(np.float64)
    if not np.all(np.isfinite(scaled)):
        raise AudioError(f"{source} holds NaN or infinite samples", "pass finite samples")
    mono = scaled.mean(axis=1) if scaled.ndim == 2 else scaled
    peak = float(np.max(np.abs(mono))) if mono.size else 0.0
    if peak > 1.0:  # float samples on an integer scale: bring them into [-1, 1]
        mono = mono / peak
    return mono.astype(np.float32)


def frame_energies_db(samples: np.ndarray, rate: int, frame_seconds: float = 0.03) -> np.ndarray:
    """RMS level (dBFS) of consecutive frames."""
    n = max(1, int(rate * frame_seconds))
    count = len(samples) // n
    if count == 0:
        return np.array([20 * np.log10(np.sqrt(np.mean(samples ** 2)) + 1e-12)])
    frames = samples[: count * n].reshape(count, n).astype(np.float64)
    return 20 * np.log10(np.sqrt(np.mean(frames ** 2, axis=1)) + 1e-12)


def check_speech(samples: np.ndarray, rate: int, source: str = "clip",
                 check: SpeechCheck = SpeechCheck()) -> None:
    """Raises AudioError when the clip is silent or holds only a steady sound."""
    levels = frame_energies_db(samples, rate, check.frame_seconds)
    loud = float(np.percentile(levels, 95))
    quiet = float(np.percentile(levels, 10))
    if float(levels.max()) < check.floor_dbfs:
        raise AudioError(
            f"{source} is silent (loudest part {levels.max():.0f} dBFS)",
            "check the microphone level or the file; speak the command closer to the microphone",
        )
    if loud - quiet < check.min_dynamic_db:
        raise AudioError(
            f"{source} holds no speech: a steady sound at {loud:.0f} dBFS with no rise and fall",
            "record the spoken command again, with less background noise",
        )
