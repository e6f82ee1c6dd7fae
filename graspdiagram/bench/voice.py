"""Voice benchmark: spoken commands synthesised with espeak-ng, recognised and interpreted.

Across voices x speeds x noise, a command is right when both its intent and its object are
right: a pick must match the stored name it was said with; a learn must store a name that
sounds like the spoken one, as the speaker judges it (simulated.voice.accepts: the same name,
or phonemes alike by pronounce.sound_similarity >= PERSON_ACCEPTS; `right_spelt` also counts
learns stored exactly under the spoken name). Where the robot asks ("did you say X?", "which
one?"), the speaker answers as a person would (simulated.voice.answer_words): "yes" when the
robot's reading sounds like the name or names the object meant, else the name again, alone,
slowly (ANSWER_SLOWER of the speed, same voice and noise); the turns are counted. Every other
outcome is either *refused* (nothing happens: unknown intent, unknown or uncertain object, a
question that ends without an answer the robot understands) or a *wrong action* (the robot
would pick another object or learn the object under a name that does not sound like it); both
rates are reported, and each split by whether the spoken name is in the code's object
vocabulary ("in-list") or not ("out-of-list", the common case for a learn).

Round trip: every learn the robot carried out is then requested in another voice (the set's
next one), another speed and a pick phrasing drawn from the set, among all the stored names
(the set's store plus every name learned, each with the pronunciation key of its readings); it
is right when the request resolves to the object learned (`round_trip`, split in-list /
out-of-list by the spoken name).

Latency is measured from the end of the audio (the whole clip in memory) to the interpreted
command or question: recognition + rescoring + parse + match (`latency_s`); each answer's
own latency is reported apart.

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
from graspdiagram.language.pronounce import make_key
from graspdiagram.language.semantic import default_encoder
from graspdiagram.simulated.voice import ANSWER_SLOWER, accepts, answer_words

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
    names_in_prompt: bool = False  # WhisperConfig.names_in_prompt
    vad: bool = False  # WhisperConfig.vad
    beam_size: int = 5
    listed_similarity: str = "sound"  # RescoreConfig.listed_similarity
    round_trip: bool = True  # request every learned object again in another voice and phrasing
    sample: int | None = None  # a seeded sample of this many of the set's commands (A/B on a subset)
    sample_seed: int = 7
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
    what = named.what
    if config.commands_per_condition != reference.commands_per_condition:
        what += (f"; {config.commands_per_condition} commands per condition instead of "
                 f"{reference.commands_per_condition}")
    if config.sample is not None:
        what += f"; a seeded sample (seed {config.sample_seed}) of {config.sample} of its commands"
    return replace(named, what=what) if what != named.what else named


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
    """The benchmark's commands: per condition, a seeded draw of templates and objects (and,
    with `sample`, a seeded sample of them, in the set's order)."""
    commands = _all_commands(config)
    if config.sample is not None and not 1 <= config.sample <= len(commands):
        raise GraspDiagramError(f"--sample {config.sample} is not a sample of the {len(commands)} commands of the "
                                f"{config.set} set", f"pass --sample between 1 and {len(commands)}, or leave it "
                                "out for the whole set")
    if config.sample is not None and config.sample < len(commands):
        keep = np.random.default_rng(config.sample_seed).choice(len(commands), config.sample, replace=False)
        commands = [commands[i] for i in sorted(keep)]
    return commands


def _all_commands(config: VoiceBenchConfig) -> list[SpokenCommand]:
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
    """Intent right, and the object: the stored name for a pick; for a learn, a name that the
    speaker takes for the one they said (it sounds like it: simulated.voice.accepts)."""
    if result.intent != command.intent or not result.ok:
        return False
    if command.intent == "pick":
        return result.match == command.object
    return accepts(result.object, command.object)


# ---- the benchmark ----------------------------------------------------------------------------


def outcome(command: SpokenCommand, result) -> str:
    """"right", "refused" (nothing would happen) or "wrong" (the robot would do something else)."""
    if command_is_right(command, result):
        return "right"
    return "wrong" if result.ok else "refused"


def make_recognizer(config: VoiceBenchConfig):
    return rescore.make_recognizer(config.model_dir, config.window_s, config.first_window_s,
                                   config.encoder, config.denoise, config.rescore,
                                   names_in_prompt=config.names_in_prompt, vad=config.vad,
                                   beam_size=config.beam_size,
                                   listed_similarity=config.listed_similarity)  # run_voice_bench loads it before the clock starts


MAX_TURNS = 6  # a bound on the bench's loop only: the interpreter drops a command after ConfirmConfig.max_turns


class _Robot:
    """The recognizer and the interpreter over one store (names, embeddings, pronunciation keys)."""

    def __init__(self, recognizer, encoder, config: VoiceBenchConfig, names, keys=None):
        self.recognizer, self.encoder, self.config = recognizer, encoder, config
        self.names = list(names)
        self.embeddings = encoder.encode(self.names)  # what registration stores
        self.keys = [(keys or {}).get(n, "") for n in self.names]
        self.confirm = ConfirmConfig() if config.confirm else None

    def hear(self, clip):
        start = time.perf_counter()
        transcript = self.recognizer.transcribe(clip, hotwords=self.names)
        result = interpret_transcript(transcript, self.names, self.embeddings, threshold=self.config.threshold,
                                      encoder=self.encoder, confirm=self.confirm, keys=self.keys)
        return transcript, result, time.perf_counter() - start

    def answer(self, question, clip):
        start = time.perf_counter()
        heard = self.recognizer.transcribe(clip, hotwords=self.names)
        result = interpret_answer(question, heard, self.names, self.embeddings, threshold=self.config.threshold,
                                  encoder=self.encoder, confirm=self.confirm, keys=self.keys)
        return heard, result, time.perf_counter() - start


def _speak(text: str, voice: str, wpm: int, snr: float | None, rng: np.random.Generator) -> AudioClip:
    clip = synthesize(text, voice, wpm)
    return add_noise(clip, snr, rng) if snr is not None else clip


def _converse(robot: _Robot, command: SpokenCommand, meant: str | None, rng: np.random.Generator) -> dict:
    """One request and the conversation after it: the robot's questions, the speaker's answers."""
    clip = _speak(command.text, command.voice, command.wpm, command.snr_db, rng)
    transcript, result, latency = robot.hear(clip)
    first = result
    turns, dialogue, answer_latency = 0, [], []
    while result.intent == CONFIRM and turns < MAX_TURNS:
        turns += 1
        said = answer_words(result, command.object, meant)
        slow = max(80, int(round(command.wpm * ANSWER_SLOWER)))
        heard, answer, seconds = robot.answer(result, _speak(said, command.voice, slow, command.snr_db, rng))
        dialogue.append(dict(question=result.message, answer=said, answer_heard=heard.heard or heard.text,
                             answer_understood=parse_answer(heard.heard or heard.text) == parse_answer(said)
                             if said in ("yes", "no") else None, latency_s=seconds))
        answer_latency.append(seconds)
        result = answer
    return dict(transcript=transcript.heard or transcript.text, understood=transcript.text,
                alternatives=list(transcript.alternatives), ambiguous=list(transcript.ambiguous),
                readings=list(transcript.readings), first_intent=first.intent, first_message=first.message,
                confirm=first.intent == CONFIRM, turns=turns, dialogue=dialogue, got_intent=result.intent,
                got_object=result.object, got_match=result.match, got_ok=result.ok, similarity=result.similarity,
                sound=result.sound, message=result.message, latency_s=latency, answer_latency_s=answer_latency,
                clip_s=clip.seconds, window_s=transcript.window_s, result=result)


def run_voice_bench(config: VoiceBenchConfig = VoiceBenchConfig(), progress: bool = True,
                    recognizer=None) -> dict:
    recognizer = recognizer or make_recognizer(config)
    encoder = default_encoder()
    names = list(config.known_objects)
    if hasattr(recognizer, "load"):
        recognizer.load()
    robot = _Robot(recognizer, encoder, config, names)

    commands = make_commands(config)
    rng = np.random.default_rng(config.seed + 1)
    # Warm-up (first-call allocations), not counted.
    robot.hear(synthesize("robot, pick up the box", config.voices[0], 175))

    rows = []
    for command in tqdm(commands, desc=f"voice bench ({config.set})", disable=not progress, unit="clip"):
        said = _converse(robot, command, command.object if command.intent == "pick" else None, rng)
        result = said.pop("result")
        rows.append(dict(**asdict(command), **said, right=command_is_right(command, result),
                         right_spelt=command.intent == "learn" and result.ok and result.intent == "learn"
                         and same_name(result.object, command.object),
                         outcome=outcome(command, result), in_list=is_listed(command.object),
                         key=make_key(result.object, result.readings) if result.ok and result.intent == "learn" else ""))
    trips = _round_trips(config, recognizer, encoder, rows, progress) if config.round_trip else []
    return summarize(config, rows, getattr(recognizer, "name", type(recognizer).__name__), trips)


def _round_trips(config: VoiceBenchConfig, recognizer, encoder, rows: list[dict], progress: bool) -> list[dict]:
    """Each learn carried out, requested again in another voice, speed and phrasing among all stored names."""
    learned = [r for r in rows if r["intent"] == "learn" and r["got_ok"] and r["got_intent"] == "learn"]
    if not learned:
        return []
    stored: dict[str, str] = {}  # stored name -> key (a later learn of the same name replaces it)
    spoken_of: dict[str, set[str]] = {}  # stored name -> the spoken names learned under it
    for r in learned:
        name = " ".join(r["got_object"].split())
        stored[name] = r["key"]
        spoken_of.setdefault(name, set()).add(r["object"])
    names = list(dict.fromkeys(list(config.known_objects) + [n for n in stored if n not in config.known_objects]))
    robot = _Robot(recognizer, encoder, config, names, stored)
    rng = np.random.default_rng(config.seed + 3)
    trips = []
    for r in tqdm(learned, desc=f"round trips ({config.set})", disable=not progress, unit="clip"):
        voice = config.voices[(config.voices.index(r["voice"]) + 1) % len(config.voices)]
        wpm = config.speeds_wpm[(config.speeds_wpm.index(r["wpm"]) + 1) % len(config.speeds_wpm)]
        template = config.pick_templates[rng.integers(len(config.pick_templates))]
        target = " ".join(r["got_object"].split())
        command = SpokenCommand(_with_article(template, r["object"]), "pick", r["object"], voice, wpm, r["snr_db"])
        said = _converse(robot, command, target, rng)
        result = said.pop("result")
        resolved = result.ok and result.intent == "pick" and r["object"] in spoken_of.get(result.match or "", set())
        trips.append(dict(**asdict(command), learned_as=target, learned_voice=r["voice"], learned_text=r["text"],
                          **said, right=bool(resolved), outcome="right" if resolved else
                          ("wrong" if result.ok else "refused"), in_list=r["in_list"]))
    return trips


def _rates(rows: list[dict]) -> dict:
    n = len(rows)
    count = lambda what: sum(r["outcome"] == what for r in rows)  # noqa: E731
    return dict(n=n, right=count("right"), accuracy=_ratio(count("right"), n),
                refused_rate=_ratio(count("refused"), n), wrong_action_rate=_ratio(count("wrong"), n))


LIST_SPLIT = ("in-list", "out-of-list")  # is the spoken name in the code's object vocabulary


def _by_list(rows: list[dict]) -> dict:
    return {split: _rates([r for r in rows if r["in_list"] == (split == "in-list")]) for split in LIST_SPLIT}


def _turns(rows: list[dict]) -> dict:
    n = len(rows)
    turns = [r["turns"] for r in rows]
    return dict(mean=round(float(np.mean(turns)), 3) if n else None, max=int(max(turns)) if n else None,
                asked=sum(t > 0 for t in turns), histogram={str(k): turns.count(k) for k in sorted(set(turns))})


def summarize(config: VoiceBenchConfig, rows: list[dict], recognizer_name: str, trips: list[dict] = ()) -> dict:
    table = []
    for voice, wpm, snr in itertools.product(config.voices, config.speeds_wpm, config.snr_db):
        cell = [r for r in rows if (r["voice"], r["wpm"], r["snr_db"]) == (voice, wpm, snr)]
        table.append(dict(voice=voice, wpm=wpm, noise=_noise(snr), **_rates(cell),
                          intent_accuracy=_ratio(sum(r["got_intent"] == r["intent"] for r in cell), len(cell))))
    latencies = np.array([r["latency_s"] for r in rows])
    answer_latencies = [x for r in rows for x in r["answer_latency_s"]]
    trips = list(trips)
    learns = [r for r in rows if r["intent"] == "learn"]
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
        # learns stored exactly under the spoken name (case, spaces, a plural aside), not only alike in sound
        "learn_right_spelt": _ratio(sum(r["right_spelt"] for r in learns), len(learns)),
        "turns": {**_turns(rows), "by_intent": {i: _turns([r for r in rows if r["intent"] == i])
                                                for i in ("pick", "learn")}},
        # every learn carried out, requested again in another voice and phrasing among all stored names
        "round_trip": {**_rates(trips), "round_trip_rate": _rates(trips)["accuracy"], "by_list": _by_list(trips),
                       "learns_carried_out": len(trips), "learns": len(learns),
                       # learned (any name) and then found again, over every learn said
                       "end_to_end": _ratio(sum(t["right"] for t in trips), len(learns)),
                       "end_to_end_by_list": {split: _ratio(
                           sum(t["right"] for t in trips if t["in_list"] == (split == "in-list")),
                           sum(r["in_list"] == (split == "in-list") for r in learns)) for split in LIST_SPLIT},
                       "turns": _turns(trips)},
        "table": table,
        "latency_s": {
            "median": float(np.median(latencies)) if len(latencies) else None,
            "p90": float(np.percentile(latencies, 90)) if len(latencies) else None,
            "median_2s_clips": float(np.median(two_s)) if len(two_s) else None,
            "median_all_utterances": float(np.median(np.concatenate([latencies, answer_latencies])))
            if len(latencies) else None,
            "n_2s_clips": int(len(two_s)),
            "clip_s_median": float(np.median([r["clip_s"] for r in rows])) if rows else None,
        },
        # commands the robot asked about ("did you say X?") before acting or dropping them
        "confirm": {
            "rate": _ratio(sum(r["confirm"] for r in rows), len(rows)),
            **{k: v for k, v in _rates([r for r in rows if r["confirm"]]).items() if k != "accuracy"},
            "answers_misheard": sum(d["answer_understood"] is False for r in rows for d in r["dialogue"]),
            "answer_latency_median_s": float(np.median(answer_latencies)) if answer_latencies else None,
        },
        # clips that a first pass in a short window left unsure, heard again in the full one
        "full_window_rate": _ratio(sum(r["window_s"] >= config.window_s for r in rows), len(rows))
        if config.rescore and config.first_window_s and config.first_window_s < config.window_s else None,
        "errors": [r for r in rows if not r["right"]],
        "rows": rows,
        "round_trip_rows": trips,
    }


def _noise(snr: float | None) -> str:
    return "clean" if snr is None else f"{snr:g} dB SNR"


def _ratio(a: int, b: int) -> float | None:
    return round(a / b, 4) if b else None


def format_table(report: dict) -> str:
    lines = [f"set {report['set']['name']} ({report['set']['role']}), recognizer {report['recognizer']}",
             f"{'voice':<15} {'wpm':>4} {'noise':<10} {'n':>3} {'right':>5} {'accuracy':>8} {'refused':>8} {'wrong':>6}"]
    for row in report["table"]:
        if not row["n"]:
            continue
        lines.append(f"{row['voice']:<15} {row['wpm']:>4} {row['noise']:<10} {row['n']:>3} {row['right']:>5} "
                     f"{row['accuracy']:>8.3f} {row['refused_rate']:>8.3f} {row['wrong_action_rate']:>6.3f}")
    for noise, r in report["by_noise"].items():
        if not r["n"]:
            continue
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
    t, rt = report["turns"], report["round_trip"]
    lines.append(f"turns: mean {t['mean']} per command (max {t['max']}; asked on {t['asked']} of {report['n']}); "
                 f"learns spelt as said {report['learn_right_spelt']}")
    if rt["n"]:
        by = rt["by_list"]
        lines.append(f"round trip: {rt['right']}/{rt['n']} learned objects found again in another voice and phrasing "
                     f"(in-list {by['in-list']['accuracy']}, out-of-list {by['out-of-list']['accuracy']}; wrong "
                     f"{rt['wrong_action_rate']}); end to end {rt['end_to_end']} of {rt['learns']} learns")
    if report.get("full_window_rate") is not None:
        lines.append(f"heard again in the full window: {report['full_window_rate']:.3f} of clips")
    return "\n".join(lines)


__all__ = ["SETS", "VoiceBenchConfig", "SpokenCommand", "set_config", "bench_set", "add_noise", "make_commands",
           "run_voice_bench", "format_table", "command_is_right", "outcome", "TARGET_RATE"]
