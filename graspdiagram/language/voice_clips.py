"""The simulated person's spoken requests: WAV clips made with espeak-ng, shipped in models/voice.

For every object name there is a "learn" and a "pick" request ("robot, learn the mug",
"robot, pick up the mug"), each spoken `clips_per_request` times in different phrasings and
voices. The choice is a seeded rule (`plan_clips`): the catalogue's voices are drawn from a
pool once per seed, each request's phrasings, voices and speeds from a generator seeded by the
seed, the intent and the object, so one object's clips do not depend on which others are made.

`write_clips` renders the plan with a synthesiser (espeak-ng, graspdiagram.bench.voice.synthesize,
passed in by the `graspdiagram voice clips` command), trims the silence around the speech, and
writes 16 kHz mono 16-bit WAVs, `manifest.json` (intent -> object -> clips with text, voice and
speed) and a README with the command that made them. `load_manifest` reads the folder back and
`VoiceManifest.load` gives a clip as an AudioClip; a missing or damaged manifest or clip raises
ModelFileError naming the command that regenerates it.
"""

from __future__ import annotations

import hashlib
import json
import zlib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Iterable, Protocol, Sequence

import numpy as np
import soundfile

from graspdiagram.atomic import json_text, replacing, write_text
from graspdiagram.errors import AudioError, GraspDiagramError, ModelFileError
from graspdiagram.language.audio import TARGET_RATE, AudioClip, frame_energies_db, load_audio
from graspdiagram.language.intent import LEARN, PICK
from graspdiagram.paths import models_dir

INTENTS = (LEARN, PICK)
MANIFEST = "manifest.json"
FORMAT = 1
REGENERATE = "graspdiagram voice clips --out models/voice"

# What a person calls an object whose card name is not how one says it.
SPOKEN_NAMES = {
    "duck_toy": "rubber duck",
    "marker_blue": "blue marker",
    "marker_red": "red marker",
    "screw_long": "long screw",
    "screw_short": "short screw",
    "wood_block": "wooden block",
}


def spoken_name(card_name: str) -> str:
    """The name the person says for an object's card name ("marker_blue" -> "blue marker")."""
    return SPOKEN_NAMES.get(card_name, card_name.replace("_", " "))


@dataclass(frozen=True)
class ClipConfig:
    """How the clips are chosen and cut; written into the manifest."""

    seed: int = 0
    voice_pool: tuple[str, ...] = ("en-us", "en-gb-x-rp", "en-gb-scotland", "en-us+f3", "en-029", "en-gb+m3")
    voices: int = 3  # drawn from the pool per seed
    speeds_wpm: tuple[int, ...] = (150, 165)
    pitch: int = 50
    clips_per_request: int = 2
    learn_phrasings: tuple[str, ...] = ("robot, learn the {}", "please learn this {}", "robot, remember the {}")
    pick_phrasings: tuple[str, ...] = ("robot, pick up the {}", "please pick up the {}", "robot, bring me the {}")
    trim_below_peak_db: float = 40.0  # frames quieter than the loudest by more than this are silence
    pad_s: float = 0.1  # silence kept before and after the speech

    def phrasings(self, intent: str) -> tuple[str, ...]:
        return self.learn_phrasings if intent == LEARN else self.pick_phrasings


@dataclass(frozen=True)
class VoiceClip:
    """One spoken request and the WAV (relative to the manifest's folder) that holds it."""

    intent: str  # "learn" | "pick"
    object: str  # the object's card name
    name: str  # the name said (spoken_name)
    text: str
    voice: str  # espeak-ng voice
    wpm: int
    pitch: int
    file: str = ""
    seconds: float = 0.0
    sha256: str = ""


class Synthesizer(Protocol):
    def __call__(self, text: str, voice: str, wpm: int, *, pitch: int) -> AudioClip: ...


# ---- the seeded rule ---------------------------------------------------------------------------


def catalogue_voices(config: ClipConfig) -> tuple[str, ...]:
    """The `config.voices` voices of the pool this seed speaks with, in pool order."""
    if not 1 <= config.voices <= len(config.voice_pool):
        raise GraspDiagramError(f"{config.voices} voices asked of a pool of {len(config.voice_pool)}",
                                "ask for between 1 and as many voices as the pool holds")
    rng = np.random.default_rng(config.seed)
    chosen = set(rng.choice(len(config.voice_pool), size=config.voices, replace=False).tolist())
    return tuple(v for i, v in enumerate(config.voice_pool) if i in chosen)


def plan_request(intent: str, card_name: str, config: ClipConfig) -> list[VoiceClip]:
    """The clips of one request: distinct phrasings and voices, seeded by (seed, intent, object)."""
    if intent not in INTENTS:
        raise GraspDiagramError(f"unknown request intent {intent!r}", f"use one of {', '.join(INTENTS)}")
    voices = catalogue_voices(config)
    phrasings = config.phrasings(intent)
    n = config.clips_per_request
    if not 1 <= n <= min(len(voices), len(phrasings)):
        raise GraspDiagramError(f"{n} clips per request need as many voices and phrasings "
                                f"({len(voices)} voices, {len(phrasings)} {intent} phrasings)",
                                "lower clips_per_request or add voices / phrasings")
    rng = np.random.default_rng([config.seed, zlib.crc32(intent.encode()), zlib.crc32(card_name.encode())])
    texts = rng.permutation(len(phrasings))[:n]
    who = rng.permutation(len(voices))[:n]
    speeds = rng.integers(len(config.speeds_wpm), size=n)
    name = spoken_name(card_name)
    return [VoiceClip(intent=intent, object=card_name, name=name, text=phrasings[t].format(name),
                      voice=voices[v], wpm=int(config.speeds_wpm[s]), pitch=config.pitch,
                      file=f"{intent}/{card_name}_{k}.wav")
            for k, (t, v, s) in enumerate(zip(texts, who, speeds))]


def plan_clips(card_names: Iterable[str], config: ClipConfig) -> list[VoiceClip]:
    """Every object's learn and pick clips (not yet rendered: no duration or hash)."""
    return [clip for name in card_names for intent in INTENTS for clip in plan_request(intent, name, config)]


# ---- rendering ---------------------------------------------------------------------------------


def trim_silence(clip: AudioClip, below_peak_db: float, pad_s: float) -> AudioClip:
    """The clip from its first to its last frame within `below_peak_db` of the loudest, plus `pad_s`."""
    frame = max(1, int(clip.rate * 0.03))
    levels = frame_energies_db(clip.samples, clip.rate)
    loud = np.flatnonzero(levels > levels.max() - below_peak_db)
    pad = int(round(pad_s * clip.rate))
    start = max(0, int(loud[0]) * frame - pad)
    stop = min(len(clip.samples), (int(loud[-1]) + 1) * frame + pad)
    return AudioClip(samples=clip.samples[start:stop].copy(), rate=clip.rate, sequence=clip.sequence,
                     source=clip.source)


def render_clip(clip: VoiceClip, config: ClipConfig, synthesize: Synthesizer) -> AudioClip:
    """The clip's speech, synthesised and trimmed (16 kHz mono float)."""
    speech = synthesize(clip.text, clip.voice, clip.wpm, pitch=clip.pitch)
    if speech.rate != TARGET_RATE:
        raise AudioError(f"the synthesiser gave {speech.rate} Hz audio", f"resample it to {TARGET_RATE} Hz")
    return trim_silence(speech, config.trim_below_peak_db, config.pad_s)


def _write_wav(path: Path, audio: AudioClip) -> str:
    """Writes 16-bit PCM; returns the file's sha256."""
    with replacing(path, suffix=".wav") as tmp:
        soundfile.write(str(tmp), np.clip(audio.samples, -1.0, 1.0), audio.rate, subtype="PCM_16", format="WAV")
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ---- the manifest ------------------------------------------------------------------------------


@dataclass(frozen=True)
class VoiceManifest:
    """The clips of a folder: `requests[intent][object]` lists an object's clips."""

    folder: Path
    config: ClipConfig
    made_with: str  # the synthesiser's version line
    requests: dict[str, dict[str, tuple[VoiceClip, ...]]] = field(default_factory=dict)

    @property
    def objects(self) -> list[str]:
        return sorted(set(self.requests.get(LEARN, {})) | set(self.requests.get(PICK, {})))

    @property
    def all_clips(self) -> list[VoiceClip]:
        return [c for intent in INTENTS for name in sorted(self.requests.get(intent, {}))
                for c in self.requests[intent][name]]

    def clips(self, intent: str, card_name: str) -> tuple[VoiceClip, ...]:
        """The clips of "learn X" / "pick up X" for the object with card name `card_name`."""
        found = self.requests.get(intent, {}).get(card_name)
        if not found:
            raise GraspDiagramError(
                f"no spoken '{intent}' clip for object {card_name!r} in {self.folder} "
                f"(it has clips for {', '.join(self.objects) or 'no object'})",
                f"make them: {REGENERATE} --objects {card_name}, or pass --say FILE with your own recording")
        return found

    def load(self, clip: VoiceClip, sequence: int = 0) -> AudioClip:
        """The clip's audio; a missing, altered or unreadable file raises ModelFileError."""
        path = self.folder / clip.file
        fix = f"regenerate the clips: {REGENERATE}"
        if not path.is_file():
            raise ModelFileError(f"voice clip {path} is missing", fix)
        if hashlib.sha256(path.read_bytes()).hexdigest() != clip.sha256:
            raise ModelFileError(f"voice clip {path} is damaged (it differs from the file {MANIFEST} lists)", fix)
        try:
            return load_audio(path, sequence=sequence)
        except AudioError as err:
            raise ModelFileError(f"voice clip {path} cannot be read: {err.problem}", fix) from err

    def as_json(self) -> dict:
        return {
            "format": FORMAT,
            "made_with": self.made_with,
            "command": regenerate_command(self.config.seed),
            "rate": TARGET_RATE,
            "sample_format": "PCM_16 mono WAV",
            "config": asdict(self.config),
            "requests": {intent: {name: [_clip_json(c) for c in self.requests[intent][name]]
                                  for name in sorted(self.requests.get(intent, {}))}
                         for intent in INTENTS},
        }


def _clip_json(clip: VoiceClip) -> dict:
    out = asdict(clip)
    del out["intent"], out["object"]  # the keys above it
    return out


def regenerate_command(seed: int) -> str:
    return f"{REGENERATE} --seed {seed}"


def default_folder() -> Path:
    return models_dir() / "voice"


def load_manifest(folder: str | Path | None = None) -> VoiceManifest:
    """The manifest of `folder` (default models/voice), checked for the fields it needs."""
    folder = Path(folder) if folder is not None else default_folder()
    path = folder / MANIFEST
    fix = f"regenerate the clips: {REGENERATE}"
    if not path.is_file():
        raise ModelFileError(f"voice clip manifest {path} is missing", fix)
    try:
        data = json.loads(path.read_text())
        if data.get("format") != FORMAT:
            raise ValueError(f"format {data.get('format')!r}, this code reads format {FORMAT}")
        known = {f.name for f in fields(ClipConfig)}
        config = ClipConfig(**{k: tuple(v) if isinstance(v, list) else v
                               for k, v in data["config"].items() if k in known})
        requests = {intent: {name: tuple(VoiceClip(intent=intent, object=name, **c) for c in clips)
                             for name, clips in data["requests"].get(intent, {}).items()}
                    for intent in INTENTS}
        made_with = str(data["made_with"])
    except (ValueError, KeyError, TypeError, AttributeError) as err:  # JSONDecodeError is a ValueError
        raise ModelFileError(f"voice clip manifest {path} is damaged ({err})", fix) from err
    return VoiceManifest(folder=folder, config=config, made_with=made_with, requests=requests)


# ---- writing a folder --------------------------------------------------------------------------


def write_clips(out: str | Path, card_names: Sequence[str], config: ClipConfig, synthesize: Synthesizer,
                made_with: str) -> VoiceManifest:
    """Renders the objects' clips into `out` with manifest.json and README.md.

    When `out` already holds a manifest made with the same config, its other objects' clips
    are kept (regenerating a few objects); one made with another config is replaced only as a
    whole (every object named), so a folder never mixes two rules. WAVs no clip lists are removed.
    """
    out = Path(out)
    kept: dict[str, dict[str, tuple[VoiceClip, ...]]] = {intent: {} for intent in INTENTS}
    old = None
    if (out / MANIFEST).is_file():
        try:
            old = load_manifest(out)
        except ModelFileError:  # a damaged manifest is replaced
            old = None
    if old is not None:
        if old.config == config:
            kept = {intent: {n: c for n, c in old.requests[intent].items() if n not in card_names}
                    for intent in INTENTS}
        elif set(old.objects) - set(card_names):
            raise GraspDiagramError(
                f"{out} holds clips made with other settings (seed {old.config.seed}) for "
                f"{', '.join(sorted(set(old.objects) - set(card_names)))}",
                "regenerate every object (leave out --objects), use that --seed, or choose another --out")
    requests = kept
    for clip in plan_clips(card_names, config):
        audio = render_clip(clip, config, synthesize)
        digest = _write_wav(out / clip.file, audio)
        done = VoiceClip(**{**asdict(clip), "seconds": round(audio.seconds, 3), "sha256": digest})
        requests[clip.intent][clip.object] = requests[clip.intent].get(clip.object, ()) + (done,)
    manifest = VoiceManifest(folder=out, config=config, made_with=made_with, requests=requests)
    write_text(out / MANIFEST, json_text(manifest.as_json()))
    write_text(out / "README.md", readme_text(manifest))
    listed = {out / c.file for c in manifest.all_clips}
    for intent in INTENTS:
        for stale in sorted((out / intent).glob("*.wav")):
            if stale not in listed:
                stale.unlink()
    return manifest


def folder_bytes(manifest: VoiceManifest) -> int:
    return sum((manifest.folder / c.file).stat().st_size for c in manifest.all_clips)


def readme_text(manifest: VoiceManifest) -> str:
    c = manifest.config
    clips = manifest.all_clips
    seconds = sum(x.seconds for x in clips)
    return f"""# models/voice: the simulated person's spoken requests

Made by `{regenerate_command(c.seed)}` with {manifest.made_with}
(`make system-deps` installs it); nothing here is needed at run time but these files.
{len(clips)} clips, {seconds:.0f} s of speech, 16 kHz mono 16-bit WAV, trimmed to the speech
plus {c.pad_s:g} s. `manifest.json` lists, per intent and object (card name in models/objects),
each clip's text, espeak-ng voice, speed (words per minute), pitch, duration and sha256.

- Voices: {', '.join(catalogue_voices(c))} (drawn with seed {c.seed} from {', '.join(c.voice_pool)}).
- Per request {c.clips_per_request} clips in distinct phrasings and voices, speeds from {', '.join(map(str, c.speeds_wpm))} wpm,
  drawn from a generator seeded by (seed, intent, object): `graspdiagram.language.voice_clips.plan_clips`.
- Learn: {' / '.join(repr(p.format('X')) for p in c.learn_phrasings)}.
- Pick: {' / '.join(repr(p.format('X')) for p in c.pick_phrasings)}.
- Names said: the card name, or `voice_clips.SPOKEN_NAMES` where people say it otherwise.

These clips are for the demo and the benches' simulated person; no setting of the recognizer
was chosen on them. Regenerate after changing the objects or the rule (`--objects NAME ...`
regenerates a few objects and keeps the others). Another espeak-ng version gives slightly
different audio (tests/test_voice_clips.py checks the durations within a tolerance).
Licence: synthesised here; BSD-3-Clause like the project.
"""


__all__ = ["ClipConfig", "VoiceClip", "VoiceManifest", "Synthesizer", "SPOKEN_NAMES", "spoken_name",
           "catalogue_voices", "plan_request", "plan_clips", "trim_silence", "render_clip", "write_clips",
           "load_manifest", "default_folder", "folder_bytes", "regenerate_command", "REGENERATE", "INTENTS"]
