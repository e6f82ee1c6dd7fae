"""Voice benchmark: spoken commands synthesised with espeak-ng, recognised and interpreted.

Across voices x speeds x noise, a command is right when both its intent and its object are
right: a pick must match the stored name it was said with, a learn must carry the spoken
name (compared without case, spaces and hyphens). Every other answer is either *refused*
(nothing happens: unknown intent, unknown or uncertain object) or a *wrong action* (the robot
would pick another object or learn the object under a wrong name); both rates are reported.
Latency is measured from the end of the audio (the whole clip in memory) to the interpreted
command: recognition + rescoring + parse + match.

Two disjoint command sets: "bench" (the reported one) and "dev" (other object names,
phrasings, voices, speeds and seed) on which every choice of the recognizer was made.
"""

from __future__ import annotations

import itertools
import shutil
import subprocess
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from graspdiagram.errors import AudioError
from graspdiagram.language.audio import TARGET_RATE, AudioClip, frame_energies_db, load_audio

# What the store knows (its names are the recognizer's hotwords) ...
KNOWN_OBJECTS = (
    "screwdriver", "toy", "spoon", "red mug", "tennis ball", "water bottle", "hammer",
    "scissors", "stapler", "remote control", "teddy bear", "banana", "tape measure", "wrench",
)
# ... and names said in learn commands (new to the store).
NEW_OBJECTS = (
    "pliers", "sponge", "marker", "coffee cup", "toothbrush", "calculator", "rubber duck",
    "paint brush", "frying pan", "flashlight", "notebook", "glue stick",
)
PICK_TEMPLATES = (
    "please robot, pick up the {}", "could you pick up the {}?", "robot, grab the {}",
    "hand me the {}, please", "bring me the {}", "pick the {} up", "can you get the {} for me?",
    "take the {}",
)
LEARN_TEMPLATES = (
    "robot, learn {}", "robot, learn the {}", "learn this: {}", "this is {a} {}",
    "remember the {}", "please learn the {}",
)

# The development set: nothing in common with the above but the kind of task. Its new names
# mix ones in the recognizer's object vocabulary with ones that are not (ukulele, kazoo, ...),
# and its store holds confusable pairs (mug / jug).
DEV_KNOWN_OBJECTS = (
    "fork", "cereal box", "green apple", "phone", "sunglasses", "pepper grinder", "soda can",
    "baseball", "chopsticks", "measuring cup", "ladle", "padlock", "power drill", "mug", "jug",
    "kettlebell",
)
DEV_NEW_OBJECTS = (
    "whisk", "spatula", "headphones", "bottle opener", "soap dish", "light bulb", "tissue box",
    "hair brush", "wallet", "candle", "thermos", "clothes peg", "cutting board", "tea kettle",
    "ukulele", "kazoo", "harmonica", "snow globe", "metronome",
)
DEV_PICK_TEMPLATES = (
    "robot, please fetch the {}", "pick up the {} please", "could you grab the {} for me?",
    "give me the {}", "I need the {}", "robot, lift the {}", "hey robot, can you pass me the {}?",
    "would you pick up the {}", "get the {}", "grasp the {}, robot",
)
DEV_LEARN_TEMPLATES = (
    "robot, remember this {}", "learn this object: {}", "this object is called {a} {}",
    "robot, memorize the {}", "here is {a} {}, learn it", "please remember the {}",
    "new object: {}", "okay robot, learn the {}",
)


@dataclass(frozen=True)
class SpokenCommand:
    text: str
    intent: str
    object: str
    voice: str
    wpm: int
    snr_db: float | None


@dataclass(frozen=True)
class VoiceBenchConfig:
    voices: tuple[str, ...] = ("en-us", "en-gb+f3")
    speeds_wpm: tuple[int, ...] = (140, 190)
    snr_db: tuple[float | None, ...] = (None, 20.0, 10.0)  # None: clean
    commands_per_condition: int = 16
    pick_fraction: float = 0.625
    seed: int = 0
    model_dir: str | None = None
    window_s: float = 30.0  # the encoder's audio window (WhisperConfig.window_s)
    first_window_s: float | None = 10.0  # a faster first pass (RescoreConfig.first_window_s)
    encoder: str = "auto"  # WhisperConfig.encoder
    denoise: bool = True  # WhisperConfig.denoise.enabled
    threshold: float = 0.6
    known_objects: tuple[str, ...] = KNOWN_OBJECTS
    new_objects: tuple[str, ...] = NEW_OBJECTS
    pick_templates: tuple[str, ...] = PICK_TEMPLATES
    learn_templates: tuple[str, ...] = LEARN_TEMPLATES
    name: str = "bench"
    rescore: bool = True  # False: the free beam search alone (for comparison)
    extra: dict = field(default_factory=dict)


def dev_config(**overrides) -> VoiceBenchConfig:
    """The development set (see DEV_*): other voices, speeds, seed, names and phrasings."""
    values = dict(voices=("en-us+m3", "en-gb-x-rp", "en+f2", "en-gb-scotland"), speeds_wpm=(150, 200),
                  commands_per_condition=10, seed=100, known_objects=DEV_KNOWN_OBJECTS,
                  new_objects=DEV_NEW_OBJECTS, pick_templates=DEV_PICK_TEMPLATES,
                  learn_templates=DEV_LEARN_TEMPLATES, name="dev")
    values.update(overrides)
    return VoiceBenchConfig(**values)


# ---- synthesis --------------------------------------------------------------------------------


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


def add_noise(clip: AudioClip, snr_db: float, rng: np.random.Generator) -> AudioClip:
    """White noise at `snr_db` relative to the speech (the frames within 30 dB of the loudest)."""
    x = clip.samples.astype(np.float64)
    levels = frame_energies_db(x, clip.rate)
    n = max(1, int(clip.rate * 0.03))
    active = np.repeat(levels > levels.max() - 30.0, n)[: len(x)]
    speech_power = float(np.mean(x[: len(active)][active] ** 2)) if active.any() else float(np.mean(x ** 2))
    noise = rng.normal(0.0, np.sqrt(speech_power / 10 ** (snr_db / 10)), size=len(x))
    y = x + noise
    peak = np.max(np.abs(y))
    if peak > 1.0:
        y /= peak
    return AudioClip(samples=y.astype(np.float32), rate=clip.rate, sequence=clip.sequence,
                     source=f"{clip.source}+noise{snr_db:g}dB")


def _with_article(template: str, name: str) -> str:
    article = "an" if name[0].lower() in "aeiou" else "a"
    return template.replace("{a}", article).format(name)


def make_commands(config: VoiceBenchConfig) -> list[SpokenCommand]:
    """The benchmark's commands: per condition, a seeded draw of templates and objects."""
    rng = np.random.default_rng(config.seed)
    commands = []
    for voice, wpm, snr in itertools.product(config.voices, config.speeds_wpm, config.snr_db):
        n_pick = int(round(config.commands_per_condition * config.pick_fraction))
        for k in range(config.commands_per_condition):
            if k < n_pick:
                template = config.pick_templates[rng.integers(len(config.pick_templates))]
                name = config.known_objects[rng.integers(len(config.known_objects))]
                intent = "pick"
            else:
                template = config.learn_templates[rng.integers(len(config.learn_templates))]
                name = config.new_objects[rng.integers(len(config.new_objects))]
                intent = "learn"
            commands.append(SpokenCommand(_with_article(template, name), intent, name, voice, wpm, snr))
    return commands


def _same_name(a: str, b: str) -> bool:
    squash = lambda s: "".join(ch for ch in s.lower() if ch.isalnum())  # noqa: E731
    return squash(a) == squash(b)


def command_is_right(command: SpokenCommand, result) -> bool:
    """Intent right, and the object: the stored name for a pick, the spoken name for a learn."""
    if result.intent != command.intent:
        return False
    if command.intent == "pick":
        return result.ok and result.match == command.object
    return _same_name(result.object, command.object)


# ---- the benchmark ----------------------------------------------------------------------------


def outcome(command: SpokenCommand, result) -> str:
    """"right", "refused" (nothing would happen) or "wrong" (the robot would do something else)."""
    if command_is_right(command, result):
        return "right"
    return "wrong" if result.ok else "refused"


def make_recognizer(config: VoiceBenchConfig):
    from graspdiagram.language.rescore import make_recognizer as make

    return make(config.model_dir, config.window_s, config.first_window_s, config.encoder, config.denoise,
                config.rescore)  # run_voice_bench loads it before the clock starts


def run_voice_bench(config: VoiceBenchConfig = VoiceBenchConfig(), progress: bool = True,
                    recognizer=None) -> dict:
    from tqdm import tqdm

    from graspdiagram.language.interpret import interpret_transcript
    from graspdiagram.language.semantic import default_encoder

    recognizer = recognizer or make_recognizer(config)
    encoder = default_encoder()
    names = list(config.known_objects)
    embeddings = encoder.encode(names)  # what registration stores
    if hasattr(recognizer, "load"):
        recognizer.load()

    commands = make_commands(config)
    rng = np.random.default_rng(config.seed + 1)
    # Warm-up (first-call allocations), not counted.
    warm = synthesize("robot, pick up the box", config.voices[0], 175)
    interpret_transcript(recognizer.transcribe(warm, names), names, embeddings, encoder=encoder)

    rows = []
    for command in tqdm(commands, desc=f"voice bench ({config.name})", disable=not progress, unit="clip"):
        clip = synthesize(command.text, command.voice, command.wpm)
        if command.snr_db is not None:
            clip = add_noise(clip, command.snr_db, rng)
        start = time.perf_counter()  # the clip has ended and is in memory
        transcript = recognizer.transcribe(clip, hotwords=names)
        result = interpret_transcript(transcript, names, embeddings, threshold=config.threshold, encoder=encoder)
        latency = time.perf_counter() - start
        rows.append(dict(**asdict(command), transcript=transcript.heard or transcript.text,
                         understood=result.text, alternatives=list(transcript.alternatives),
                         ambiguous=list(transcript.ambiguous), got_intent=result.intent,
                         got_object=result.object, got_match=result.match, similarity=result.similarity,
                         message=result.message, right=command_is_right(command, result),
                         outcome=outcome(command, result), latency_s=latency, clip_s=clip.seconds,
                         window_s=transcript.window_s))
    return summarize(config, rows, getattr(recognizer, "name", type(recognizer).__name__))


def _rates(rows: list[dict]) -> dict:
    n = len(rows)
    count = lambda what: sum(r["outcome"] == what for r in rows)  # noqa: E731
    return dict(n=n, right=count("right"), accuracy=_ratio(count("right"), n),
                refused_rate=_ratio(count("refused"), n), wrong_action_rate=_ratio(count("wrong"), n))


def summarize(config: VoiceBenchConfig, rows: list[dict], recognizer_name: str) -> dict:
    table = []
    for voice, wpm, snr in itertools.product(config.voices, config.speeds_wpm, config.snr_db):
        cell = [r for r in rows if (r["voice"], r["wpm"], r["snr_db"]) == (voice, wpm, snr)]
        table.append(dict(voice=voice, wpm=wpm, noise=_noise(snr), **_rates(cell),
                          intent_accuracy=_ratio(sum(r["got_intent"] == r["intent"] for r in cell), len(cell))))
    latencies = np.array([r["latency_s"] for r in rows])
    two_s = np.array([r["latency_s"] for r in rows if 1.5 <= r["clip_s"] <= 2.5])
    return {
        "set": config.name,
        "recognizer": recognizer_name,
        "config": {k: v for k, v in asdict(config).items() if k != "extra"},
        **_rates(rows),
        "accuracy_by_intent": {i: _ratio(sum(r["right"] for r in rows if r["intent"] == i),
                                         sum(r["intent"] == i for r in rows)) for i in ("pick", "learn")},
        "by_noise": {_noise(snr): _rates([r for r in rows if r["snr_db"] == snr]) for snr in config.snr_db},
        "table": table,
        "latency_s": {
            "median": float(np.median(latencies)) if len(latencies) else None,
            "p90": float(np.percentile(latencies, 90)) if len(latencies) else None,
            "median_2s_clips": float(np.median(two_s)) if len(two_s) else None,
            "n_2s_clips": int(len(two_s)),
            "clip_s_median": float(np.median([r["clip_s"] for r in rows])) if rows else None,
        },
        # clips that a first pass in a short window left unsure, heard again in the full one
        "full_window_rate": _ratio(sum(r["window_s"] >= config.window_s for r in rows), len(rows))
        if config.rescore and config.first_window_s and config.first_window_s < config.window_s else None,
        "errors": [r for r in rows if not r["right"]],
        "rows": rows,
    }


def _noise(snr: float | None) -> str:
    return "clean" if snr is None else f"{snr:g} dB SNR"


def _ratio(a: int, b: int) -> float | None:
    return round(a / b, 4) if b else None


def format_table(report: dict) -> str:
    lines = [f"set {report['set']}, recognizer {report['recognizer']}",
             f"{'voice':<15} {'wpm':>4} {'noise':<10} {'n':>3} {'right':>5} {'accuracy':>8} {'refused':>8} {'wrong':>6}"]
    for row in report["table"]:
        lines.append(f"{row['voice']:<15} {row['wpm']:>4} {row['noise']:<10} {row['n']:>3} {row['right']:>5} "
                     f"{row['accuracy']:>8.3f} {row['refused_rate']:>8.3f} {row['wrong_action_rate']:>6.3f}")
    for noise, r in report["by_noise"].items():
        lines.append(f"{'all':<15} {'':>4} {noise:<10} {r['n']:>3} {r['right']:>5} {r['accuracy']:>8.3f} "
                     f"{r['refused_rate']:>8.3f} {r['wrong_action_rate']:>6.3f}")
    lat = report["latency_s"]
    lines.append(f"overall accuracy {report['accuracy']:.3f} over {report['n']} clips "
                 f"(pick {report['accuracy_by_intent']['pick']}, learn {report['accuracy_by_intent']['learn']}); "
                 f"refused {report['refused_rate']:.3f}, wrong action {report['wrong_action_rate']:.3f}")
    lines.append(f"latency median {lat['median']:.3f} s (p90 {lat['p90']:.3f} s); "
                 f"median on 1.5-2.5 s clips {lat['median_2s_clips'] or float('nan'):.3f} s (n={lat['n_2s_clips']})")
    if report.get("full_window_rate") is not None:
        lines.append(f"heard again in the full window: {report['full_window_rate']:.3f} of clips")
    return "\n".join(lines)


__all__ = ["VoiceBenchConfig", "SpokenCommand", "dev_config", "synthesize", "add_noise", "make_commands",
           "run_voice_bench", "format_table", "command_is_right", "outcome", "espeak_path", "TARGET_RATE"]
