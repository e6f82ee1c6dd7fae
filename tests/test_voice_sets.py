"""The voice bench's evaluation set stays out of the code's lists (docs/evaluation.md).

Every list in graspdiagram/language/ (the object vocabulary, the command frames, the prompt,
the parser's lexicon, any tuple, set or dict of strings at module level) is gathered here by
walking the modules, not by naming them, so a list added later is checked too. An eval name
declared unlisted (EVAL_UNLISTED) may appear in none of them, at least half of the eval names
must appear in none, and no eval phrasing may hold a command frame ("pick up the X") or a
phrase of three words or more of any listed text around its name.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import re

import pytest

import graspdiagram.language as language
from graspdiagram.bench import voice as bench
from graspdiagram.language.object_vocabulary import is_listed, object_vocabulary
from graspdiagram.language.rescore import COMMAND_FRAMES

SLOT = "xslotx"  # the object's place in a normalised phrasing


def words(text: str) -> tuple[str, ...]:
    """Lower-case words of letters, digits and apostrophes; punctuation and case dropped."""
    return tuple(re.findall(r"[a-z0-9']+", text.lower().replace("{}", f" {SLOT} ").replace("{a}", " a ")))


def _strings(value, seen: set[int]) -> list[str]:
    if isinstance(value, str):
        return [value]
    if id(value) in seen:
        return []
    seen.add(id(value))
    if isinstance(value, dict):
        return [s for k, v in value.items() for s in _strings(k, seen) + _strings(v, seen)]
    if isinstance(value, (tuple, list, set, frozenset)):
        return [s for v in value for s in _strings(v, seen)]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return [s for f in dataclasses.fields(value) for s in _strings(getattr(value, f.name), seen)]
    return []


def language_texts() -> list[tuple[str, ...]]:
    """Every string held at module level in graspdiagram.language (docstrings aside), one entry
    per line, as word tuples; and the object vocabulary's names."""
    texts: list[str] = list(object_vocabulary())
    for info in pkgutil.iter_modules(language.__path__):
        module = importlib.import_module(f"{language.__name__}.{info.name}")
        for name, value in vars(module).items():
            if name.startswith("__") or getattr(value, "__module__", module.__name__) != module.__name__:
                continue
            seen: set[int] = set()
            texts += _strings(value, seen)
    return [w for text in texts for line in re.split(r"[\n.?!]", text) if (w := words(line))]


def contains(seq: tuple[str, ...], part: tuple[str, ...]) -> bool:
    n = len(part)
    return n > 0 and any(seq[i:i + n] == part for i in range(len(seq) - n + 1))


def leaked_names(names, texts) -> list[str]:
    """The names that some listed text holds as a whole-word phrase."""
    return [n for n in names if any(contains(t, words(n)) for t in texts)]


def leaked_phrasings(templates, texts, frames) -> list[str]:
    """The phrasings that hold a command frame around the name, or a run of three or more
    words of a listed text on either side of it."""
    bad = []
    for template in templates:
        said = words(template)
        frame_hit = any(contains(said, words(before) + (SLOT,) + words(after)) for before, after, _ in frames)
        k = said.index(SLOT)
        sides = [side for side in (said[:k], said[k + 1:]) if len(side) >= 3]
        text_hit = any(contains(t, side[i:i + 3]) for side in sides for i in range(len(side) - 2) for t in texts)
        if frame_hit or text_hit:
            bad.append(template)
    return bad


@pytest.fixture(scope="module")
def texts():
    return language_texts()


def test_the_walk_finds_the_lists_it_must_check(texts):
    # Sanity of the walk itself: it sees the vocabulary, the frames and the prompt.
    assert ("hair", "brush") in texts
    assert ("pick", "up", "the") in texts
    assert any(contains(t, ("grab", "it", "please")) for t in texts)


def test_eval_unlisted_names_are_in_no_list(texts):
    assert leaked_names(bench.EVAL_UNLISTED, texts) == []
    assert not any(is_listed(n) for n in bench.EVAL_UNLISTED)


def test_at_least_half_the_eval_names_are_in_no_list(texts):
    pool = bench.EVAL_KNOWN_OBJECTS + bench.EVAL_NEW_OBJECTS
    assert set(bench.EVAL_UNLISTED) <= set(pool)
    outside = set(pool) - set(leaked_names(pool, texts))
    assert set(bench.EVAL_UNLISTED) <= outside
    assert 2 * len(outside) >= len(pool)
    # learn names in no list are the common case for a user: most of the eval learns
    assert 2 * len(outside & set(bench.EVAL_NEW_OBJECTS)) > len(bench.EVAL_NEW_OBJECTS)


def test_eval_phrasings_are_outside_the_frames_and_lists(texts):
    templates = bench.EVAL_PICK_TEMPLATES + bench.EVAL_LEARN_TEMPLATES
    assert leaked_phrasings(templates, texts, COMMAND_FRAMES) == []


def test_the_checks_catch_a_leak(texts):
    # A name or phrasing put into a list is found: the checks above can fail.
    assert leaked_names(["stethoscope"], texts + [("stethoscope",)]) == ["stethoscope"]
    assert leaked_names(["pizza cutter"], texts + [("a", "pizza", "cutter", "here")]) == ["pizza cutter"]
    assert leaked_phrasings(["um, could you fetch the {}?"], texts,
                            COMMAND_FRAMES + (("could you fetch the", "", "pick"),)) == ["um, could you fetch the {}?"]
    assert leaked_phrasings(["robot, please memorise this: {}"], texts + [("please", "memorise", "this")],
                            COMMAND_FRAMES) == ["robot, please memorise this: {}"]
    # ... and the old reported set's phrasings, written into the frames, would be caught
    assert leaked_phrasings(bench.SEEN_PICK_TEMPLATES, texts, COMMAND_FRAMES)


def test_eval_shares_no_name_or_phrasing_with_the_development_sets():
    eval_names = set(bench.EVAL_KNOWN_OBJECTS + bench.EVAL_NEW_OBJECTS)
    dev_names = set(bench.DEV_KNOWN_OBJECTS + bench.DEV_NEW_OBJECTS + bench.SEEN_KNOWN_OBJECTS
                    + bench.SEEN_NEW_OBJECTS)
    assert not eval_names & dev_names
    eval_templates = {words(t) for t in bench.EVAL_PICK_TEMPLATES + bench.EVAL_LEARN_TEMPLATES}
    dev_templates = {words(t) for t in bench.DEV_PICK_TEMPLATES + bench.DEV_LEARN_TEMPLATES
                     + bench.SEEN_PICK_TEMPLATES + bench.SEEN_LEARN_TEMPLATES}
    assert not eval_templates & dev_templates


def test_sets_and_roles():
    roles = {s.name: s.role for s in bench.SETS}
    assert roles == {"dev": "development", "dev-seen": "development", "eval": "evaluation"}
    assert all(s.bench == "voice" for s in bench.SETS)
    eval_config = bench.set_config("eval")
    assert eval_config.known_objects == bench.EVAL_KNOWN_OBJECTS and eval_config.seed != bench.set_config("dev").seed
    seen = bench.set_config("dev-seen")
    assert (eval_config.voices, eval_config.speeds_wpm) == (seen.voices, seen.speeds_wpm)
    assert bench.bench_set(eval_config).role == "evaluation"
    assert bench.bench_set(bench.set_config("eval", seed=1)).role == "external"


# ---- the imitation evaluation's spoken requests (models/voice, held out) ------------------------


@pytest.fixture(scope="module")
def clips():
    from graspdiagram.language.voice_clips import load_manifest

    return load_manifest()


def test_the_imitation_eval_clips_use_names_and_phrasings_in_no_list(texts, clips):
    """The eval objects' clips are called by names and said in phrasings that no list of the
    code holds (nothing in graspdiagram/language may learn them: they live in models/voice)."""
    from graspdiagram.bench.sets import GRASP_EVAL_OBJECTS

    held = clips.config.heldout
    assert held is not None and set(held.objects) == set(GRASP_EVAL_OBJECTS)
    names = [held.name(card) for card in held.objects]
    assert len(set(names)) == len(names) and all(names)
    assert leaked_names(names, texts) == [] and not any(is_listed(n) for n in names)
    assert leaked_phrasings(held.learn_phrasings + held.pick_phrasings, texts, COMMAND_FRAMES) == []
    said = [c for c in clips.all_clips if c.object in GRASP_EVAL_OBJECTS]
    assert {c.name for c in said} == set(names)
    assert all(contains(words(c.text), words(c.name)) for c in said)


def test_the_imitation_eval_clips_share_no_phrasing_or_voice_with_development(clips):
    from graspdiagram.bench.sets import GRASP_DEV_OBJECTS, GRASP_EVAL_OBJECTS

    def phrasing(c):
        return words(c.text.replace(c.name, "{}"))

    ev = [c for c in clips.all_clips if c.object in GRASP_EVAL_OBJECTS]
    dev = [c for c in clips.all_clips if c.object in GRASP_DEV_OBJECTS]
    dev_phrasings = {phrasing(c) for c in dev} | {words(t) for t in bench.DEV_PICK_TEMPLATES + bench.DEV_LEARN_TEMPLATES
                                                   + bench.SEEN_PICK_TEMPLATES + bench.SEEN_LEARN_TEMPLATES}
    assert not {phrasing(c) for c in ev} & dev_phrasings
    dev_voices = {c.voice for c in dev} | set(bench.set_config("dev").voices) | set(bench.set_config("dev-seen").voices)
    assert not {c.voice for c in ev} & dev_voices
    assert not {c.voice for c in clips.answer_clips if c.object in GRASP_EVAL_OBJECTS} & dev_voices
