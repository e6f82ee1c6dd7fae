"""What the simulated person says, and how it reaches the robot: a shipped espeak-ng clip
(models/voice), a clip synthesised now (espeak-ng, for objects without shipped clips), a
recording of one's own, or the plain text (quick runs, no speech recognition).

Every mode says the same words: the phrasing of language/voice_clips.py's seeded rule, so a
text run and a spoken run differ only in the hearing. A repeated request (the robot did not
understand) takes the request's next clip: another phrasing and voice.

When the robot asks ("did you say 'metro gnome'?", "which one: the red marker or the blue
marker?"), the person answers as a person would (`answer_words`): "yes" when the robot's
reading sounds like the name they said (or names the object they meant), else the name again,
alone, and slowly (`PersonVoice.answer`: the request's voice at ANSWER_SLOWER of its speed).
"""

from __future__ import annotations

import enum
from dataclasses import replace
from pathlib import Path

from graspdiagram.errors import GraspDiagramError
from graspdiagram.language.audio import AudioClip, load_audio
from graspdiagram.language.espeak import espeak_path, synthesize
from graspdiagram.language.intent import LEARN, PICK
from graspdiagram.language.names import same_name
from graspdiagram.language.pronounce import sound_similarity
from graspdiagram.language.voice_clips import (
    ClipConfig,
    Synthesizer,
    VoiceManifest,
    load_heldout,
    load_manifest,
    plan_request,
    render_clip,
    spoken_name,
)


# The person takes the robot's reading for their name from this sound similarity on
# (pronounce.sound_similarity; stricter than the robot's own match of a request by sound).
PERSON_ACCEPTS = 0.8
ANSWER_SLOWER = 0.7  # a name said again, alone, at this fraction of the speaker's speed


def answer_words(question, name: str, meant: str | None = None) -> str:
    """What the person says to the robot's question (an interpret.Interpretation with intent
    "confirm"): `name` is the name they said, `meant` the stored name of the object they mean
    (a pick). "yes" where the robot asks about it, else the name again, alone."""
    if question.confirms == LEARN and not question.options:
        return "yes" if accepts(question.object, name) else name
    if question.confirms == PICK and not question.options and meant is not None:
        return "yes" if question.match is not None and same_name(question.match, meant) else name
    return name


def accepts(reading: str, name: str) -> bool:
    """Whether the person takes the robot's reading for the name they said."""
    return bool(reading) and (same_name(reading, name) or sound_similarity(reading, name) >= PERSON_ACCEPTS)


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
        self.config = manifest.config if manifest is not None else ClipConfig(heldout=load_heldout())
        self.recordings = dict(recordings or {})  # (intent, card name) -> a WAV of one's own

    def name(self, card_name: str) -> str:
        """What the person calls the object (the held-out name for an evaluation object)."""
        return spoken_name(card_name, self.config)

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


    def answer(self, question, card_name: str, turn: int = 1, meant: str | None = None) -> AudioClip | str:
        """The answer to the robot's question about a request for `card_name` (turn k: the
        k-th question): "yes", or the name alone, slowly, in the voice of the request's
        clip k (a shipped answer clip where the manifest has one, else espeak-ng now)."""
        words = answer_words(question, self.name(card_name), meant)
        planned = plan_request(PICK if question.confirms == PICK else LEARN, card_name, self.config)
        clip = planned[(turn - 1) % len(planned)]
        if self.mode is VoiceMode.TEXT:
            return words
        if self.mode is VoiceMode.CLIPS and self.manifest is not None:
            shipped = self.manifest.answer_clip(words, clip.voice, card_name)
            if shipped is not None:
                return self.manifest.load(shipped)
        if self.synthesize is None:
            raise GraspDiagramError(f"no shipped answer clip says {words!r} in voice {clip.voice}, and espeak-ng is "
                                    "not installed to say it", "install espeak-ng (make system-deps), or regenerate "
                                    "the clips: graspdiagram voice clips --out models/voice")
        slow = max(80, int(round(clip.wpm * ANSWER_SLOWER)))
        return render_clip(replace(clip, text=words, wpm=slow), self.config, self.synthesize)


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
