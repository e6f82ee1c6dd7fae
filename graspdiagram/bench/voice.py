"""Voice benchmark: spoken commands synthesised with espeak-ng, recognised and interpreted.

Across voices x speeds x noise, a command is right when both its intent and its object are
right: a pick must match the stored name it was said with, a learn must carry the spoken
name (compared without case, spaces and hyphens). Every other answer is either *refused*
(nothing happens: unknown intent, unknown or uncertain object, a confirmation the speaker
denies) or a *wrong action* (the robot would pick another object or learn the object under a
wrong name); both rates are reported, and each split by whether the spoken name is in the
code's object vocabulary ("in-list") or not ("out-of-list", the common case for a learn).
Latency is measured from the end of the audio (the whole clip in memory) to the interpreted
command: recognition + rescoring + parse + match.

The sets (SETS, docs/evaluation.md): "dev" (development: every choice of the recognizer is
made on it), "dev-seen" (development: the old reported set, whose names and phrasings the
object vocabulary and the command frames were written after) and "eval" (evaluation: other
names, at least half in no list of the code, and phrasings outside the command frames;
tests/test_voice_sets.py keeps them out of the code's lists).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from tqdm import tqdm

from graspdiagram.bench.sets import BenchSet
from graspdiagram.errors import GraspDiagramError
from graspdiagram.language import rescore
from graspdiagram.language.audio import TARGET_RATE, AudioClip, frame_energies_db
from graspdiagram.language.intent import parse_answer
from graspdiagram.language.interpret import CONFIRM, ConfirmConfig, interpret_answer, interpret_transcript
from graspdiagram.language.espeak import synthesize
from graspdiagram.language.names import same_name
from graspdiagram.language.object_vocabulary import is_listed
from graspdiagram.language.semantic import default_encoder

# ---- the sets ---------------------------------------------------------------------------------

SETS: tuple[BenchSet, ...] = (
    BenchSet("voice", "dev", "development",
             "espeak-ng voices en-us+m3, en-gb-x-rp, en+f2, en-gb-scotland at 150/200 wpm, seed 100, "
             "names and phrasings DEV_* (a third of the learn names in no list of the code)"),
    BenchSet("voice", "dev-seen", "development",
             "the reported set before 2026-12-18 (voices en-us, en-gb+f3 at 140/190 wpm, seed 0): the object "
             "vocabulary and the command frames were written after it and hold its names and phrasings"),
    BenchSet("voice", "eval", "evaluation",
             "voices en-us, en-gb+f3 at 140/190 wpm, seed 2026, names EVAL_* (more than half in no list of "
             "the code) and phrasings outside the command frames"),
)
SET_NAMES = tuple(s.name for s in SETS)

# dev-seen: what the store knows (its names are the recognizer's hotwords) ...
SEEN_KNOWN_OBJECTS = (
    "screwdriver", "toy", "spoon", "red mug", "tennis ball", "water bottle", "hammer",
    "scissors", "stapler", "remote control", "teddy bear", "banana", "tape measure", "wrench",
)
# ... and names said in learn commands (new to the store).
SEEN_NEW_OBJECTS = (
    "pliers", "sponge", "marker", "coffee cup", "toothbrush", "calculator", "rubber duck",
    "paint brush", "frying pan", "flashlight", "notebook", "glue stick",
)
SEEN_PICK_TEMPLATES = (
    "please robot, pick up the {}", "could you pick up the {}?", "robot, grab the {}",
    "hand me the {}, please", "bring me the {}", "pick the {} up", "can you get the {} for me?",
    "take the {}",
)
SEEN_LEARN_TEMPLATES = (
    "robot, learn {}", "robot, learn the {}", "learn this: {}", "this is {a} {}",
    "remember the {}", "please learn the {}",
)

# dev: nothing in common with the above but the kind of task. Its new names mix ones in the
# recognizer's object vocabulary with ones that are not (ukulele, kazoo, ...), and its store
# holds confusable pairs (mug / jug).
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

# eval: names and phrasings of their own, written for this set and kept out of the code's
# lists (tests/test_voice_sets.py). The names the object vocabulary happens to hold are
# everyday ones; the rest (EVAL_UNLISTED) must stay in no list.
EVAL_KNOWN_OBJECTS = (
    "rolling pin", "teapot", "alarm clock", "hole punch", "oven mitt", "chess piece", "keyboard",
    "stopwatch", "binoculars", "pocket knife", "whistle", "tripod", "lantern", "trophy",
)
EVAL_NEW_OBJECTS = (
    "saucepan", "tweezers", "measuring tape", "picture frame",
    "stethoscope", "tambourine", "hourglass", "xylophone", "nutcracker", "kaleidoscope",
    "pizza cutter", "butter dish",
)
EVAL_UNLISTED = (
    "stopwatch", "binoculars", "pocket knife", "whistle", "tripod", "lantern", "trophy",
    "stethoscope", "tambourine", "hourglass", "xylophone", "nutcracker", "kaleidoscope",
    "pizza cutter", "butter dish",
)
EVAL_PICK_TEMPLATES = (
    "um, could you fetch the {}?", "robot, would you mind passing me the {}, please?",
    "please lift up the {} for me", "I'd like the {}, thanks", "hey, go get me the {}",
    "the {}, could you grab it?", "may I please have the {}", "robot, uh, retrieve the {}",
    "would you please collect the {}", "okay so, pick out the {}",
)
EVAL_LEARN_TEMPLATES = (
    "um, what you see here is {a} {}", "robot, please memorise this: {}",
    "I'd like you to learn what {a} {} looks like", "store this object as {a} {}",
    "uh, can you remember this {}?", "here we have {a} {}, please learn it",
    "{}, learn that name, robot", "could you save this as the {}", "please register the new {}",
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
    """One run of the bench; the defaults are the dev set's (set_config gives the others)."""

    set: str = "dev"  # a name in SETS; any override of the set's data makes the run external
    voices: tuple[str, ...] = ("en-us+m3", "en-gb-x-rp", "en+f2", "en-gb-scotland")
    speeds_wpm: tuple[int, ...] = (150, 200)
    snr_db: tuple[float | None, ...] = (None, 20.0, 10.0)  # None: clean
    commands_per_condition: int = 10
    pick_fraction: float = 0.625
    seed: int = 100
    model_dir: str | None = None
    window_s: float = 30.0  # the encoder's audio window (WhisperConfig.window_s)
    first_window_s: float | None = 10.0  # a faster first pass (RescoreConfig.first_window_s)
    encoder: str = "auto"  # WhisperConfig.encoder
    denoise: bool = True  # WhisperConfig.denoise.enabled
    threshold: float = 0.6
    known_objects: tuple[str, ...] = DEV_KNOWN_OBJECTS
    new_objects: tuple[str, ...] = DEV_NEW_OBJECTS
    pick_templates: tuple[str, ...] = DEV_PICK_TEMPLATES
    learn_templates: tuple[str, ...] = DEV_LEARN_TEMPLATES
    rescore: bool = True  # False: the free beam search alone (for comparison)
    confirm: bool = True  # the robot may ask "did you say X?" (interpret.ConfirmConfig); False: never
    extra: dict = field(default_factory=dict)


# Per set, what differs from VoiceBenchConfig's defaults (the dev set).
_SET_DATA: dict[str, dict] = {
    "dev": {},
    "dev-seen": dict(voices=("en-us", "en-gb+f3"), speeds_wpm=(140, 190), commands_per_condition=16, seed=0,
                     known_objects=SEEN_KNOWN_OBJECTS, new_objects=SEEN_NEW_OBJECTS,
                     pick_templates=SEEN_PICK_TEMPLATES, learn_templates=SEEN_LEARN_TEMPLATES),
    "eval": dict(voices=("en-us", "en-gb+f3"), speeds_wpm=(140, 190), commands_per_condition=16, seed=2026,
                 known_objects=EVAL_KNOWN_OBJECTS, new_objects=EVAL_NEW_OBJECTS,
                 pick_templates=EVAL_PICK_TEMPLATES, learn_templates=EVAL_LEARN_TEMPLATES),
}
# Fields that say which commands are made: changing one makes other data than the set's.
_DATA_FIELDS = ("voices", "speeds_wpm", "snr_db", "seed", "known_objects", "new_objects", "pick_templates",
                "learn_templates", "pick_fraction")


def set_config(name: str, **overrides) -> VoiceBenchConfig:
    """The config of the set `name` (SETS), with `overrides` (recognizer options, or data)."""
    if name not in _SET_DATA:
        raise GraspDiagramError(f"unknown voice bench set {name!r}", f"pass --set with one of {', '.join(SET_NAMES)}")
    return VoiceBenchConfig(set=name, **{**_SET_DATA[name], **overrides})


def bench_set(config: VoiceBenchConfig) -> BenchSet:
    """The set a run's commands come from: the named one, or external when its data was changed
    (fewer commands per condition keep it the set's: a prefix of the same draw per condition
    is not guaranteed, so a shortened run says so in `what`)."""
    named = next(s for s in SETS if s.name == config.set)
    reference = set_config(config.set)
    changed = [f for f in _DATA_FIELDS if getattr(config, f) != getattr(reference, f)]
    if changed:
        return BenchSet(named.bench, f"{named.name}+changed", "external",
                        f"the {named.name} set with other {', '.join(changed)}")
    if config.commands_per_condition != reference.commands_per_condition:
        return replace(named, what=f"{named.what}; {config.commands_per_condition} commands per condition "
                                   f"instead of {reference.commands_per_condition}")
    return named


# ---- synthesis --------------------------------------------------------------------------------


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


def command_is_right(command: SpokenCommand, result) -> bool:
    """Intent right, and the object: the stored name for a pick, the spoken name for a learn."""
    if result.intent != command.intent:
        return False
    if command.intent == "pick":
        return result.ok and result.match == command.object
    return same_name(result.object, command.object)


# ---- the benchmark ----------------------------------------------------------------------------


def outcome(command: SpokenCommand, result) -> str:
    """"right", "refused" (nothing would happen) or "wrong" (the robot would do something else)."""
    if command_is_right(command, result):
        return "right"
    return "wrong" if result.ok else "refused"


def make_recognizer(config: VoiceBenchConfig):
    return rescore.make_recognizer(config.model_dir, config.window_s, config.first_window_s,
                                   config.encoder, config.denoise, config.rescore)  # run_voice_bench loads it before the clock starts


def run_voice_bench(config: VoiceBenchConfig = VoiceBenchConfig(), progress: bool = True,
                    recognizer=None) -> dict:
    recognizer = recognizer or make_recognizer(config)
    encoder = default_encoder()
    names = list(config.known_objects)
    embeddings = encoder.encode(names)  # what registration stores
    if hasattr(recognizer, "load"):
        recognizer.load()

    commands = make_commands(config)
    rng = np.random.default_rng(config.seed + 1)
    answers = np.random.default_rng(config.seed + 2)  # the speaker's yes / no, apart from the commands' noise
    confirm = ConfirmConfig() if config.confirm else None
    # Warm-up (first-call allocations), not counted.
    warm = synthesize("robot, pick up the box", config.voices[0], 175)
    interpret_transcript(recognizer.transcribe(warm, names), names, embeddings, encoder=encoder)

    rows = []
    for command in tqdm(commands, desc=f"voice bench ({config.set})", disable=not progress, unit="clip"):
        clip = synthesize(command.text, command.voice, command.wpm)
        if command.snr_db is not None:
            clip = add_noise(clip, command.snr_db, rng)
        start = time.perf_counter()  # the clip has ended and is in memory
        transcript = recognizer.transcribe(clip, hotwords=names)
        result = interpret_transcript(transcript, names, embeddings, threshold=config.threshold, encoder=encoder,
                                      confirm=confirm)
        latency = time.perf_counter() - start
        understood = result.text
        asked = dict(confirm=result.intent == CONFIRM, question=result.message if result.intent == CONFIRM else "")
        if result.intent == CONFIRM:  # the speaker answers truthfully, in the same voice and noise
            meant = command_is_right(command, replace_intent(result))
            options = YES_ANSWERS if meant else NO_ANSWERS
            said = options[answers.integers(len(options))]
            answer = synthesize(said, command.voice, command.wpm)
            if command.snr_db is not None:
                answer = add_noise(answer, command.snr_db, answers)
            start = time.perf_counter()
            heard = recognizer.transcribe(answer, hotwords=())
            result = interpret_answer(result, heard, names, embeddings, threshold=config.threshold,
                                      encoder=encoder, confirm=confirm)
            asked.update(answer=said, answer_heard=heard.text, answer_latency_s=time.perf_counter() - start,
                         answer_understood=parse_answer(heard.text) == parse_answer(said))
        rows.append(dict(**asked, **asdict(command), transcript=transcript.heard or transcript.text,
                         understood=understood, alternatives=list(transcript.alternatives),
                         ambiguous=list(transcript.ambiguous), got_intent=result.intent,
                         got_object=result.object, got_match=result.match, similarity=result.similarity,
                         message=result.message, right=command_is_right(command, result),
                         outcome=outcome(command, result), latency_s=latency, clip_s=clip.seconds,
                         window_s=transcript.window_s, in_list=is_listed(command.object)))
    return summarize(config, rows, getattr(recognizer, "name", type(recognizer).__name__))


YES_ANSWERS = ("yes", "yes, that's right", "yeah")
NO_ANSWERS = ("no", "no, that's wrong", "nope")


def replace_intent(question):
    """A "confirm" interpretation as the command a "yes" would carry out."""
    return replace(question, intent=question.confirms, ok=True)


def _rates(rows: list[dict]) -> dict:
    n = len(rows)
    count = lambda what: sum(r["outcome"] == what for r in rows)  # noqa: E731
    return dict(n=n, right=count("right"), accuracy=_ratio(count("right"), n),
                refused_rate=_ratio(count("refused"), n), wrong_action_rate=_ratio(count("wrong"), n))


LIST_SPLIT = ("in-list", "out-of-list")  # is the spoken name in the code's object vocabulary


def _by_list(rows: list[dict]) -> dict:
    return {split: _rates([r for r in rows if r["in_list"] == (split == "in-list")]) for split in LIST_SPLIT}


def summarize(config: VoiceBenchConfig, rows: list[dict], recognizer_name: str) -> dict:
    table = []
    for voice, wpm, snr in itertools.product(config.voices, config.speeds_wpm, config.snr_db):
        cell = [r for r in rows if (r["voice"], r["wpm"], r["snr_db"]) == (voice, wpm, snr)]
        table.append(dict(voice=voice, wpm=wpm, noise=_noise(snr), **_rates(cell),
                          intent_accuracy=_ratio(sum(r["got_intent"] == r["intent"] for r in cell), len(cell))))
    latencies = np.array([r["latency_s"] for r in rows])
    answer_latencies = [r["answer_latency_s"] for r in rows if r["confirm"]]
    two_s = np.array([r["latency_s"] for r in rows if 1.5 <= r["clip_s"] <= 2.5])
    return {
        "set": bench_set(config).as_json(),
        "recognizer": recognizer_name,
        **_rates(rows),
        "accuracy_by_intent": {i: _ratio(sum(r["right"] for r in rows if r["intent"] == i),
                                         sum(r["intent"] == i for r in rows)) for i in ("pick", "learn")},
        "by_list": _by_list(rows),
        "by_intent_and_list": {i: _by_list([r for r in rows if r["intent"] == i]) for i in ("pick", "learn")},
        "by_noise": {_noise(snr): _rates([r for r in rows if r["snr_db"] == snr]) for snr in config.snr_db},
        "table": table,
        "latency_s": {
            "median": float(np.median(latencies)) if len(latencies) else None,
            "p90": float(np.percentile(latencies, 90)) if len(latencies) else None,
            "median_2s_clips": float(np.median(two_s)) if len(two_s) else None,
            "n_2s_clips": int(len(two_s)),
            "clip_s_median": float(np.median([r["clip_s"] for r in rows])) if rows else None,
        },
        # commands the robot asked about ("did you say X?") before acting or dropping them
        "confirm": {
            "rate": _ratio(sum(r["confirm"] for r in rows), len(rows)),
            **{k: v for k, v in _rates([r for r in rows if r["confirm"]]).items() if k != "accuracy"},
            "answers_misheard": sum(r["confirm"] and not r["answer_understood"] for r in rows),
            "answer_latency_median_s": float(np.median(answer_latencies)) if answer_latencies else None,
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
    lines = [f"set {report['set']['name']} ({report['set']['role']}), recognizer {report['recognizer']}",
             f"{'voice':<15} {'wpm':>4} {'noise':<10} {'n':>3} {'right':>5} {'accuracy':>8} {'refused':>8} {'wrong':>6}"]
    for row in report["table"]:
        lines.append(f"{row['voice']:<15} {row['wpm']:>4} {row['noise']:<10} {row['n']:>3} {row['right']:>5} "
                     f"{row['accuracy']:>8.3f} {row['refused_rate']:>8.3f} {row['wrong_action_rate']:>6.3f}")
    for noise, r in report["by_noise"].items():
        lines.append(f"{'all':<15} {'':>4} {noise:<10} {r['n']:>3} {r['right']:>5} {r['accuracy']:>8.3f} "
                     f"{r['refused_rate']:>8.3f} {r['wrong_action_rate']:>6.3f}")
    for intent, splits in report["by_intent_and_list"].items():
        for split, r in splits.items():
            if r["n"]:
                lines.append(f"{intent + ', ' + split:<30} {r['n']:>3} {r['right']:>5} {r['accuracy']:>8.3f} "
                             f"{r['refused_rate']:>8.3f} {r['wrong_action_rate']:>6.3f}")
    lat = report["latency_s"]
    lines.append(f"overall accuracy {report['accuracy']:.3f} over {report['n']} clips "
                 f"(pick {report['accuracy_by_intent']['pick']}, learn {report['accuracy_by_intent']['learn']}); "
                 f"refused {report['refused_rate']:.3f}, wrong action {report['wrong_action_rate']:.3f}")
    lines.append(f"latency median {lat['median']:.3f} s (p90 {lat['p90']:.3f} s); "
                 f"median on 1.5-2.5 s clips {lat['median_2s_clips'] or float('nan'):.3f} s (n={lat['n_2s_clips']})")
    c = report["confirm"]
    lines.append(f"asked to confirm: {c['rate']:.3f} of clips ({c['right']} then right, {c['n'] - c['right']} dropped "
                 f"or wrong; answer latency median {c['answer_latency_median_s'] or float('nan'):.3f} s)")
    if report.get("full_window_rate") is not None:
        lines.append(f"heard again in the full window: {report['full_window_rate']:.3f} of clips")
    return "\n".join(lines)


__all__ = ["SETS", "VoiceBenchConfig", "SpokenCommand", "set_config", "bench_set", "add_noise", "make_commands",
           "run_voice_bench", "format_table", "command_is_right", "outcome", "TARGET_RATE"]
