"""The simulated person's spoken requests: WAV clips made with espeak-ng, shipped in models/voice.

For every object name there is a "learn" and a "pick" request ("robot, learn the mug",
"robot, pick up the mug"), each spoken `clips_per_request` times in different phrasings and
voices. The choice is a seeded rule (`plan_clips`): the catalogue's voices are drawn from a
pool once per seed, each request's phrasings, voices and speeds from a generator seeded by the
seed, the intent and the object, so one object's clips do not depend on which others are made.

The objects of the imitation evaluation are held out in language too (HeldOut, read from
models/voice/heldout.json when the clips are made, and kept in the manifest): they are called
by names, asked for in phrasings and spoken in voices of their own, in no list of the code
(tests/test_voice_sets.py) and in none of the development clips. Nothing in this module holds
them, so that the code's lists cannot learn them.

Answers: the person's replies to the robot's questions ("did you say X?"), shipped too: "yes"
in every voice, and each object's name alone, slowly (`answer_wpm`), in each voice that asks
for it (`VoiceManifest.answer_clip`).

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
HELDOUT_FILE = "heldout.json"
ANSWER = "answer"  # the intent of an answer clip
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


@dataclass(frozen=True)
class HeldOut:
    """The held-out language of some objects: their names, phrasings and voices (heldout.json)."""

    objects: tuple[str, ...] = ()
    names: tuple[tuple[str, str], ...] = ()  # (card name, the name said)
    voice_pool: tuple[str, ...] = ()
    voices: int = 3
    speeds_wpm: tuple[int, ...] = (150, 165)
    learn_phrasings: tuple[str, ...] = ()
    pick_phrasings: tuple[str, ...] = ()

    def name(self, card_name: str) -> str | None:
        return dict(self.names).get(card_name)

    @staticmethod
    def from_json(data: dict) -> "HeldOut":
        names = data["names"]
        pairs = tuple(tuple(p) for p in names) if isinstance(names, list) else tuple(sorted(names.items()))
        return HeldOut(objects=tuple(data["objects"]), names=pairs, voice_pool=tuple(data["voice_pool"]),
                       voices=int(data["voices"]), speeds_wpm=tuple(int(x) for x in data["speeds_wpm"]),
                       learn_phrasings=tuple(data["learn_phrasings"]), pick_phrasings=tuple(data["pick_phrasings"]))


def load_heldout(folder: str | Path | None = None) -> HeldOut | None:
    """The held-out language in `folder` (default models/voice), or None where it has none."""
    path = Path(folder if folder is not None else default_folder()) / HELDOUT_FILE
    if not path.is_file():
        return None
    try:
        return HeldOut.from_json(json.loads(path.read_text()))
    except (ValueError, KeyError, TypeError) as err:
        raise ModelFileError(f"held-out language {path} is damaged ({err})",
                             "restore it from the repository (git checkout -- models/voice)") from err


def spoken_name(card_name: str, config: "ClipConfig | None" = None) -> str:
    """The name the person says for an object's card name ("marker_blue" -> "blue marker"; an
    object held out in `config`: its held-out name)."""
    held = config.heldout.name(card_name) if config is not None and config.heldout is not None else None
    return held or SPOKEN_NAMES.get(card_name, card_name.replace("_", " "))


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
    answer_wpm: int = 105  # a name said again, alone, slowly (the person's answer to a question)
    heldout: HeldOut | None = None  # objects with language of their own (the imitation eval's)

    def held_out(self, card_name: str) -> bool:
        return self.heldout is not None and card_name in self.heldout.objects

    def phrasings(self, intent: str, card_name: str = "") -> tuple[str, ...]:
        if self.held_out(card_name):
            return self.heldout.learn_phrasings if intent == LEARN else self.heldout.pick_phrasings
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


def catalogue_voices(config: ClipConfig, held_out: bool = False) -> tuple[str, ...]:
    """The voices of the pool this seed speaks with, in pool order (`held_out`: those of the
    held-out objects, from their own pool)."""
    pool, count = (config.heldout.voice_pool, config.heldout.voices) if held_out else (config.voice_pool, config.voices)
    if not 1 <= count <= len(pool):
        raise GraspDiagramError(f"{count} voices asked of a pool of {len(pool)}",
                                "ask for between 1 and as many voices as the pool holds")
    rng = np.random.default_rng(config.seed)
    chosen = set(rng.choice(len(pool), size=count, replace=False).tolist())
    return tuple(v for i, v in enumerate(pool) if i in chosen)


def plan_request(intent: str, card_name: str, config: ClipConfig) -> list[VoiceClip]:
    """The clips of one request: distinct phrasings and voices, seeded by (seed, intent, object)."""
    if intent not in INTENTS:
        raise GraspDiagramError(f"unknown request intent {intent!r}", f"use one of {', '.join(INTENTS)}")
    held = config.held_out(card_name)
    voices = catalogue_voices(config, held)
    phrasings = config.phrasings(intent, card_name)
    speeds_wpm = config.heldout.speeds_wpm if held else config.speeds_wpm
    n = config.clips_per_request
    if not 1 <= n <= min(len(voices), len(phrasings)):
        raise GraspDiagramError(f"{n} clips per request need as many voices and phrasings "
                                f"({len(voices)} voices, {len(phrasings)} {intent} phrasings)",
                                "lower clips_per_request or add voices / phrasings")
    rng = np.random.default_rng([config.seed, zlib.crc32(intent.encode()), zlib.crc32(card_name.encode())])
    texts = rng.permutation(len(phrasings))[:n]
    who = rng.permutation(len(voices))[:n]
    speeds = rng.integers(len(speeds_wpm), size=n)
    name = spoken_name(card_name, config)
    return [VoiceClip(intent=intent, object=card_name, name=name, text=phrasings[t].format(name),
                      voice=voices[v], wpm=int(speeds_wpm[s]), pitch=config.pitch,
                      file=f"{intent}/{card_name}_{k}.wav")
            for k, (t, v, s) in enumerate(zip(texts, who, speeds))]


def plan_clips(card_names: Iterable[str], config: ClipConfig) -> list[VoiceClip]:
    """Every object's learn and pick clips (not yet rendered: no duration or hash)."""
    return [clip for name in card_names for intent in INTENTS for clip in plan_request(intent, name, config)]


def _voice_file(voice: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in voice)


def plan_answers(card_names: Iterable[str], config: ClipConfig) -> dict[str, tuple[VoiceClip, ...]]:
    """The answers the person may give to the robot's questions: per object, its name alone,
    slowly, in each voice its requests are spoken in; under "" the word "yes" in every voice."""
    out: dict[str, tuple[VoiceClip, ...]] = {}
    voices: list[str] = []
    for card in card_names:
        name = spoken_name(card, config)
        said = list(dict.fromkeys(c.voice for intent in INTENTS for c in plan_request(intent, card, config)))
        voices += said
        out[card] = tuple(VoiceClip(intent=ANSWER, object=card, name=name, text=name, voice=v, wpm=config.answer_wpm,
                                    pitch=config.pitch, file=f"{ANSWER}/{card}_{_voice_file(v)}.wav") for v in said)
    out[""] = tuple(VoiceClip(intent=ANSWER, object="", name="yes", text="yes", voice=v, wpm=config.answer_wpm,
                              pitch=config.pitch, file=f"{ANSWER}/yes_{_voice_file(v)}.wav")
                    for v in dict.fromkeys(voices))
    return out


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
    answers: dict[str, tuple[VoiceClip, ...]] = field(default_factory=dict)  # plan_answers, rendered

    @property
    def objects(self) -> list[str]:
        return sorted(set(self.requests.get(LEARN, {})) | set(self.requests.get(PICK, {})))

    @property
    def all_clips(self) -> list[VoiceClip]:
        """Every request clip (the answers apart: answer_clips)."""
        return [c for intent in INTENTS for name in sorted(self.requests.get(intent, {}))
                for c in self.requests[intent][name]]

    @property
    def answer_clips(self) -> list[VoiceClip]:
        return [c for card in sorted(self.answers) for c in self.answers[card]]

    def answer_clip(self, words: str, voice: str, card_name: str) -> VoiceClip | None:
        """The shipped clip of the answer `words` ("yes", or the object's name) in `voice`, or None."""
        for clip in self.answers.get(card_name, ()) + self.answers.get("", ()):
            if clip.voice == voice and clip.text == words:
                return clip
        return None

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
            "answers": {card: [_clip_json(c) for c in self.answers[card]] for card in sorted(self.answers)},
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
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in data["config"].items() if k in known}
        if values.get("heldout") is not None:
            values["heldout"] = HeldOut.from_json(values["heldout"])
        config = ClipConfig(**values)
        requests = {intent: {name: tuple(VoiceClip(intent=intent, object=name, **c) for c in clips)
                             for name, clips in data["requests"].get(intent, {}).items()}
                    for intent in INTENTS}
        answers = {card: tuple(VoiceClip(intent=ANSWER, object=card, **c) for c in clips)
                   for card, clips in data.get("answers", {}).items()}
        made_with = str(data["made_with"])
    except (ValueError, KeyError, TypeError, AttributeError) as err:  # JSONDecodeError is a ValueError
        raise ModelFileError(f"voice clip manifest {path} is damaged ({err})", fix) from err
    return VoiceManifest(folder=folder, config=config, made_with=made_with, requests=requests, answers=answers)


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
    kept_answers: dict[str, tuple[VoiceClip, ...]] = {}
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
            kept_answers = {n: c for n, c in old.answers.items() if n and n not in card_names}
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
    every = sorted(set(requests[LEARN]) | set(requests[PICK]))
    answers = dict(kept_answers)
    for card, planned in plan_answers(every, config).items():
        if card and card not in card_names and card in answers:
            continue
        rendered = []
        for clip in planned:
            audio = render_clip(clip, config, synthesize)
            digest = _write_wav(out / clip.file, audio)
            rendered.append(VoiceClip(**{**asdict(clip), "seconds": round(audio.seconds, 3), "sha256": digest}))
        answers[card] = tuple(rendered)
    manifest = VoiceManifest(folder=out, config=config, made_with=made_with, requests=requests, answers=answers)
    write_text(out / MANIFEST, json_text(manifest.as_json()))
    write_text(out / "README.md", readme_text(manifest))
    listed = {out / c.file for c in manifest.all_clips + manifest.answer_clips}
    for intent in (*INTENTS, ANSWER):
        for stale in sorted((out / intent).glob("*.wav")):
            if stale not in listed:
                stale.unlink()
    return manifest


def folder_bytes(manifest: VoiceManifest) -> int:
    return sum((manifest.folder / c.file).stat().st_size for c in manifest.all_clips + manifest.answer_clips)


def readme_text(manifest: VoiceManifest) -> str:
    c = manifest.config
    clips = manifest.all_clips
    answers = manifest.answer_clips
    seconds = sum(x.seconds for x in clips + answers)
    h = c.heldout
    held = "" if h is None else f"""
Held out (the imitation evaluation's objects: {', '.join(h.objects)}): language of their own from
`{HELDOUT_FILE}` (in no list of the code; tests/test_voice_sets.py), kept in the manifest's config:
- Names: {', '.join(f"{card} '{name}'" for card, name in h.names)}.
- Voices: {', '.join(catalogue_voices(c, True))} (drawn with seed {c.seed} from {', '.join(h.voice_pool)}); speeds {', '.join(map(str, h.speeds_wpm))} wpm.
- Learn: {' / '.join(repr(p.format('X')) for p in h.learn_phrasings)}.
- Pick: {' / '.join(repr(p.format('X')) for p in h.pick_phrasings)}.
"""
    return f"""# models/voice: the simulated person's spoken requests

Made by `{regenerate_command(c.seed)}` with {manifest.made_with}
(`make system-deps` installs it); nothing here is needed at run time but these files.
{len(clips)} request clips and {len(answers)} answer clips, {seconds:.0f} s of speech, 16 kHz mono 16-bit WAV,
trimmed to the speech plus {c.pad_s:g} s. `manifest.json` lists, per intent and object (card name in
models/objects), each clip's text, espeak-ng voice, speed (words per minute), pitch, duration and sha256.

- Voices: {', '.join(catalogue_voices(c))} (drawn with seed {c.seed} from {', '.join(c.voice_pool)}).
- Per request {c.clips_per_request} clips in distinct phrasings and voices, speeds from {', '.join(map(str, c.speeds_wpm))} wpm,
  drawn from a generator seeded by (seed, intent, object): `graspdiagram.language.voice_clips.plan_clips`.
- Learn: {' / '.join(repr(p.format('X')) for p in c.learn_phrasings)}.
- Pick: {' / '.join(repr(p.format('X')) for p in c.pick_phrasings)}.
- Names said: the card name, or `voice_clips.SPOKEN_NAMES` where people say it otherwise.
- Answers (`{ANSWER}/`): "yes" in every voice, and each object's name alone at {c.answer_wpm} wpm in each voice
  that asks for it: what the person says when the robot asks "did you say X?" (simulated/voice.py).
{held}
These clips are for the demo and the benches' simulated person; no setting of the recognizer
was chosen on them. Regenerate after changing the objects or the rule (`--objects NAME ...`
regenerates a few objects and keeps the others). Another espeak-ng version gives slightly
different audio (tests/test_voice_clips.py checks the durations within a tolerance).
Licence: synthesised here; BSD-3-Clause like the project.
"""


__all__ = ["ClipConfig", "HeldOut", "VoiceClip", "VoiceManifest", "Synthesizer", "SPOKEN_NAMES", "spoken_name",
           "load_heldout", "plan_answers",
           "catalogue_voices", "plan_request", "plan_clips", "trim_silence", "render_clip", "write_clips",
           "load_manifest", "default_folder", "folder_bytes", "regenerate_command", "REGENERATE", "INTENTS"]
