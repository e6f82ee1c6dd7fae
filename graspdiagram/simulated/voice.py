"""What the simulated person says, and how it reaches the robot: a shipped espeak-ng clip
(models/voice), a clip synthesised now (espeak-ng, for objects without shipped clips), a
recording of one's own, or the plain text (quick runs, no speech recognition).

Every mode says the same words: the phrasing of language/voice_clips.py's seeded rule, so a
text run and a spoken run differ only in the hearing. A repeated request (the robot did not
understand) takes the request's next clip: another phrasing and voice.
"""

from __future__ import annotations

import enum
from pathlib import Path

from graspdiagram.errors import GraspDiagramError
from graspdiagram.language.audio import AudioClip, load_audio
from graspdiagram.language.espeak import espeak_path, synthesize
from graspdiagram.language.voice_clips import (
    ClipConfig,
    Synthesizer,
    VoiceManifest,
    load_manifest,
    plan_request,
    render_clip,
    spoken_name,
)


class VoiceMode(enum.Enum):
    CLIPS = "clips"  # the shipped WAVs
    ESPEAK = "espeak"  # synthesised now (needs espeak-ng)
    TEXT = "text"  # the words as text, no audio


class PersonVoice:
    """`request(intent, card_name, attempt)` -> what the person says (AudioClip or text)."""

    def __init__(self, mode: VoiceMode, manifest: VoiceManifest | None = None,
                 synthesize: Synthesizer | None = None, recordings: dict[tuple[str, str], Path] | None = None):
        if mode is VoiceMode.CLIPS and manifest is None:
            raise ValueError("VoiceMode.CLIPS needs the manifest")
        if mode is VoiceMode.ESPEAK and synthesize is None:
            raise ValueError("VoiceMode.ESPEAK needs a synthesizer")
        self.mode = mode
        self.manifest = manifest
        self.synthesize = synthesize
        self.config = manifest.config if manifest is not None else ClipConfig()
        self.recordings = dict(recordings or {})  # (intent, card name) -> a WAV of one's own

    @staticmethod
    def name(card_name: str) -> str:
        return spoken_name(card_name)

    def request(self, intent: str, card_name: str, attempt: int = 0) -> AudioClip | str:
        own = self.recordings.get((intent, card_name))
        if own is not None and attempt == 0:
            return load_audio(own)
        if self.mode is VoiceMode.CLIPS:
            clips = self.manifest.clips(intent, card_name)
            return self.manifest.load(clips[attempt % len(clips)])
        planned = plan_request(intent, card_name, self.config)
        clip = planned[attempt % len(planned)]
        if self.mode is VoiceMode.TEXT:
            return clip.text
        return render_clip(clip, self.config, self.synthesize)


def person_voice(mode: VoiceMode) -> PersonVoice:
    """The simulated person's voice: the shipped clips (espeak-ng, where installed, for objects
    without clips), espeak-ng for every request, or text."""
    if mode is VoiceMode.ESPEAK and espeak_path() is None:
        raise GraspDiagramError("--voice espeak needs espeak-ng", "install it (make system-deps) or use --voice clips")
    manifest = load_manifest() if mode is not VoiceMode.TEXT else None
    return PersonVoice(mode, manifest=manifest, synthesize=synthesize if espeak_path() else None)


def check_recording(path: str | Path) -> Path:
    """A --say file that exists and holds readable audio."""
    path = Path(path)
    if not path.is_file():
        raise GraspDiagramError(f"recording {path} does not exist", "give the path of a WAV file you recorded")
    load_audio(path)  # raises AudioError naming the problem
    return path
