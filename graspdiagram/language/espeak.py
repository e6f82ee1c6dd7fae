"""espeak-ng, where it is installed: spoken commands synthesised for the simulated person and
the voice benchmark (Debian's espeak-ng; `make system-deps`)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from graspdiagram.errors import AudioError
from graspdiagram.language.audio import AudioClip, load_audio


def espeak_path() -> str | None:
    return shutil.which("espeak-ng")


def synthesize(text: str, voice: str = "en-us", wpm: int = 175, *, pitch: int = 50) -> AudioClip:
    """Speech for `text` from espeak-ng, as a 16 kHz clip."""
    exe = espeak_path()
    if exe is None:
        raise AudioError("espeak-ng is not installed (needed to synthesise spoken commands)",
                         "apt-get install espeak-ng (make system-deps)")
    with tempfile.TemporaryDirectory() as tmp:
        wav = Path(tmp) / "speech.wav"
        result = subprocess.run([exe, "-v", voice, "-s", str(wpm), "-p", str(pitch), "-w", str(wav), text],
                                capture_output=True, text=True)
        if result.returncode != 0 or not wav.is_file():
            raise AudioError(f"espeak-ng failed for voice {voice!r}: {result.stderr.strip()}",
                             "list the voices with `espeak-ng --voices=en`")
        return load_audio(wav, check=None)
