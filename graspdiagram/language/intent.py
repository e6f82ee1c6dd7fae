"""Transcript -> Command: does the speaker want the robot to learn an object or pick one, and which.

A small rule-based parser, not a list of sentences:
1. normalise: case, unicode quotes, contractions ("don't" -> "do not"), punctuation kept as
   separate tokens (the recognizer's commas mark the wake word and clause ends);
2. find the first command verb pattern from a lexicon (every verb in its inflections: "grab",
   "grabs", "grabbing"; particle verbs with the particle after the object: "pick the toy up");
   what comes before it (wake word "robot", fillers, "could you", "please") is ignored, except
   a negation ("don't pick up the knife") which makes the command unknown: nothing moves;
3. the object phrase is what follows the verb up to the clause end, without determiners,
   pronouns ("bring me the ..."), politeness ("..., please", "for me"), trailing place
   phrases ("... on the table") and, for learn, the naming frame ("this object: X",
   "this is called X", "watch me grab the X").
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass

LEARN, PICK, UNKNOWN = "learn", "pick", "unknown"
INTENTS = (LEARN, PICK, UNKNOWN)


@dataclass(frozen=True)
class Command:
    intent: str  # "learn", "pick" or "unknown"
    object: str  # the object phrase, lower case ("" when none)
    text: str = ""  # the transcript it came from
    verb: str = ""  # the verb pattern that matched
    verb_words: tuple[str, ...] = ()  # the words that matched it, as said ("brings", "up")
    reason: str = ""  # why the intent is unknown (or the object empty)


# ---- lexicon ----------------------------------------------------------------------------------

_PUNCT = {",", ".", "?", "!", ":", ";"}
_CLAUSE_END = {".", "?", "!", ";"}

_CONTRACTIONS = {
    "don't": "do not", "dont": "do not", "doesn't": "does not", "didn't": "did not",
    "can't": "can not", "cannot": "can not", "won't": "will not", "shouldn't": "should not",
    "wouldn't": "would not", "couldn't": "could not", "isn't": "is not", "aren't": "are not",
    "it's": "it is", "that's": "that is", "this's": "this is", "here's": "here is",
    "what's": "what is", "there's": "there is", "let's": "let us", "i'd": "i would",
    "i'll": "i will", "i'm": "i am", "you'll": "you will", "we'd": "we would",
    "we'll": "we will", "you're": "you are", "i've": "i have", "gimme": "give me",
    "lemme": "let me", "wanna": "want to", "gotta": "got to", "pickup": "pick up",
    "pick-up": "pick up", "okay": "ok",
}

_FILLERS = {"um", "umm", "uh", "uhh", "uhm", "er", "erm", "hmm", "hm", "mm", "mhm", "ah", "eh"}

# Words that may stand before an object name and are not part of it.
_DETERMINERS = {
    "the", "a", "an", "this", "that", "these", "those", "my", "your", "our", "his", "her",
    "their", "its", "some", "any", "one", "another", "other", "yonder",
}
_RECIPIENTS = {"me", "us", "him", "her", "them", "it"}
_NEGATIONS = {"not", "never", "no", "stop", "nothing", "neither", "nor"}

# Said after the object: politeness, adverbs, the wake word.
_TRAILERS = [
    ("thank", "you"), ("thanks",), ("please",), ("now",), ("right", "now"), ("for", "me"),
    ("for", "us"), ("quickly",), ("carefully",), ("gently",), ("again",), ("too",),
    ("as", "well"), ("if", "you", "can"), ("if", "you", "could"), ("if", "you", "would"),
    ("if", "possible"), ("ok",), ("will", "you"), ("would", "you"),
    ("could", "you"), ("can", "you"), ("up",), ("over",), ("away",), ("here",), ("there",),
    ("yes",), ("so",), ("then",), ("next",), ("first",), ("instead",), ("looks", "like"),
    ("is",), ("looks",), ("buddy",), ("friend",), ("mate",),
    # the wake word at the end only after politeness: "the toy robot" is an object
    *((w, "robot") for w in ("please", "thanks", "now", "ok", "you", "then", "again")),
]
TRAILER_WORDS = frozenset(w for phrase in _TRAILERS for w in phrase)
# A place phrase after the object ("the mug on the table") starts with one of these.
_PLACE_PREPOSITIONS = {
    "from", "off", "on", "at", "to", "over", "into", "onto", "near", "next", "beside",
    "in", "under", "behind", "between", "by", "inside", "out", "with", "and", "so",
    "because", "which", "that", "if", "when", "before", "after",
}

# Naming frames that introduce a name after a learn verb.
_NAME_INTRODUCERS = [
    ("which", "is", "called"), ("that", "is", "called"), ("it", "is", "called"),
    ("is", "called"), ("known", "as"), ("called",), ("named",), ("as",), ("it", "is"),
    ("which", "is"), ("that", "is"), ("is",), ("the", "name"), ("name",),
]
_NAMING_NOUNS = {"object", "thing", "item", "one", "new"}
# No object is named by these alone ("remember not", "learn this and that"): a recognizer's
# filler for words it could not make out, not a name to learn or look up.
_NOT_A_NAME = _DETERMINERS | _RECIPIENTS | _NEGATIONS | _NAMING_NOUNS | {
    "and", "or", "to", "of", "is", "be", "yes", "well", "so", "then", "what", "how", "here", "there"}


def _inflections(verb: str) -> set[str]:
    """base, 3rd person and -ing forms (enough for commands and polite questions)."""
    forms = {verb}
    if verb.endswith(("s", "sh", "ch", "x", "z")):
        forms.add(verb + "es")
    elif verb.endswith("y") and verb[-2:-1] not in "aeiou":
        forms.add(verb[:-1] + "ies")
    else:
        forms.add(verb + "s")
    if verb.endswith("ie"):
        forms.add(verb[:-2] + "ying")
    elif verb.endswith("e") and not verb.endswith("ee"):
        forms.add(verb[:-1] + "ing")
    elif (len(verb) >= 3 and verb[-1] not in "aeiouwxy" and verb[-2] in "aeiou"
          and verb[-3] not in "aeiou" and verb in _DOUBLING):
        forms.add(verb + verb[-1] + "ing")
    else:
        forms.add(verb + "ing")
    return forms


_DOUBLING = {"grab", "get", "snatch", "nab", "grip", "stop", "set"}


@dataclass(frozen=True)
class _Pattern:
    words: tuple[frozenset[str], ...]  # each position: the accepted forms
    intent: str
    name: str
    not_followed_by: tuple[tuple[str, ...], ...] = ()  # phrases that may not come next
    needs_followed_by: frozenset[str] = frozenset()  # one of these words must come next


def _pattern(phrase: str, intent: str, inflect: bool = True, not_followed_by=(),
             needs_followed_by=()) -> _Pattern:
    words = phrase.split()
    first = _inflections(words[0]) if inflect else {words[0]}
    return _Pattern(
        words=(frozenset(first), *(frozenset({w}) for w in words[1:])),
        intent=intent, name=phrase,
        not_followed_by=tuple(tuple(p.split()) for p in not_followed_by),
        needs_followed_by=frozenset(needs_followed_by),
    )


_NOT_OBJECT = ("to", "you", "how", "what", "that", "if", "whether")
PATTERNS: list[_Pattern] = [
    # pick: multi-word patterns first (the longest match at a position wins anyway)
    _pattern("pick up", PICK), _pattern("pick out", PICK), _pattern("pick", PICK),
    _pattern("take hold of", PICK), _pattern("get hold of", PICK), _pattern("grab hold of", PICK),
    _pattern("grab", PICK), _pattern("grasp", PICK), _pattern("grip", PICK),
    _pattern("clamp", PICK), _pattern("clasp", PICK),
    _pattern("take", PICK, not_followed_by=("a look", "a picture", "a photo", "a break", "care", "off", "it easy")), _pattern("fetch", PICK),
    _pattern("get", PICK, not_followed_by=("ready", "rid", "back", "going", "started", "to know",
                                           "to work", "to go", "to see", "to be")),
    _pattern("bring", PICK), _pattern("hand", PICK, needs_followed_by=("me", "us", "over", "it", "him", "her", "them")),
    _pattern("give", PICK, needs_followed_by=("me", "us", "him", "her", "them")),
    _pattern("pass", PICK), _pattern("lift up", PICK), _pattern("lift", PICK),
    _pattern("collect", PICK), _pattern("retrieve", PICK), _pattern("seize", PICK),
    _pattern("snatch", PICK), _pattern("nab", PICK),
    _pattern("hold", PICK, not_followed_by=("on", "still", "up", "off", "it")),
    _pattern("i want", PICK, inflect=False, not_followed_by=_NOT_OBJECT),
    _pattern("i need", PICK, inflect=False, not_followed_by=_NOT_OBJECT),
    _pattern("i would like", PICK, inflect=False, not_followed_by=_NOT_OBJECT),
    _pattern("can i have", PICK, inflect=False), _pattern("could i have", PICK, inflect=False),
    _pattern("may i have", PICK, inflect=False),
    # learn
    _pattern("learn", LEARN), _pattern("memorize", LEARN), _pattern("memorise", LEARN),
    _pattern("remember", LEARN), _pattern("register", LEARN), _pattern("study", LEARN),
    _pattern("recognize", LEARN), _pattern("recognise", LEARN), _pattern("teach", LEARN),
    _pattern("save", LEARN), _pattern("store", LEARN), _pattern("record", LEARN),
    _pattern("watch", LEARN), _pattern("observe", LEARN), _pattern("look at this", LEARN),
    _pattern("show you", LEARN), _pattern("this is", LEARN, inflect=False),
    _pattern("this object is", LEARN, inflect=False), _pattern("this thing is", LEARN, inflect=False),
    _pattern("this one is", LEARN, inflect=False), _pattern("here is", LEARN, inflect=False),
    _pattern("call this", LEARN), _pattern("name this", LEARN),
    _pattern("new object", LEARN, inflect=False), _pattern("new item", LEARN, inflect=False),
    _pattern("new thing", LEARN, inflect=False),
]
_PICK_PATTERNS = [p for p in PATTERNS if p.intent == PICK]
# Pick verbs that take the receiver before the object ("bring me the X", "hand us the X").
DATIVE_VERBS = frozenset({"bring", "hand", "give", "get", "pass", "fetch"})


# ---- tokens -----------------------------------------------------------------------------------


def tokenize(text: str) -> list[str]:
    """Lower-case words and punctuation tokens, contractions expanded, fillers dropped."""
    text = unicodedata.normalize("NFKC", text).lower()
    text = text.replace("’", "'").replace("‘", "'").replace("“", " ").replace("”", " ")
    text = re.sub(r"[\"()\[\]{}<>*_~`]", " ", text)
    text = re.sub(r"\.\.\.+|…", ",", text)
    text = re.sub(r"\s[-–—]+\s|[-–—]{2,}", " , ", text)  # dashes between words mark pauses
    tokens: list[str] = []
    for raw in re.findall(r"[a-z0-9]+(?:['\-][a-z0-9]+)*|[,.?!:;]", text):
        expanded = _CONTRACTIONS.get(raw, raw)
        for word in expanded.split():
            if word not in _FILLERS:
                tokens.append(word)
    return tokens


def _match_at(tokens: list[str], i: int, pattern: _Pattern) -> int:
    """Length of the match of `pattern` at tokens[i], or 0."""
    n = len(pattern.words)
    if i + n > len(tokens):
        return 0
    for k, forms in enumerate(pattern.words):
        if tokens[i + k] not in forms:
            return 0
    following = tokens[i + n] if i + n < len(tokens) else ""
    if any(tuple(tokens[i + n: i + n + len(p)]) == p for p in pattern.not_followed_by):
        return 0
    if pattern.needs_followed_by and following not in pattern.needs_followed_by:
        return 0
    return n


def _find_verb(tokens: list[str], patterns=PATTERNS, start: int = 0) -> tuple[int, int, _Pattern] | None:
    for i in range(start, len(tokens)):
        best = None
        for pattern in patterns:
            n = _match_at(tokens, i, pattern)
            if n and (best is None or n > best[1]):
                best = (i, n, pattern)
        if best:
            return best
    return None


# ---- object phrase ----------------------------------------------------------------------------


def _strip_prefix(tokens: list[str], phrases: list[tuple[str, ...]]) -> list[str]:
    changed = True
    while changed and tokens:
        changed = False
        for phrase in phrases:
            if tuple(tokens[: len(phrase)]) == phrase and len(tokens) > len(phrase):
                tokens = tokens[len(phrase):]
                changed = True
                break
    return tokens


def _strip_trailers(tokens: list[str], keep_one: bool = True) -> list[str]:
    changed = True
    while changed and tokens:
        changed = False
        if tokens[-1] in _PUNCT:
            tokens, changed = tokens[:-1], True
            continue
        for phrase in _TRAILERS:
            n = len(phrase)
            if len(tokens) > (n if keep_one else n - 1) and tuple(tokens[-n:]) == phrase:
                tokens, changed = tokens[:-n], True
                break
    return tokens


def _cut_place_phrase(tokens: list[str]) -> list[str]:
    # The first preposition after at least one word of the name starts a place phrase.
    for k in range(1, len(tokens)):
        if tokens[k] in _PLACE_PREPOSITIONS:
            return tokens[:k]
    return tokens


def _strip_determiners(tokens: list[str]) -> list[str]:
    while len(tokens) > 1 and tokens[0] in _DETERMINERS:
        tokens = tokens[1:]
    return tokens


_CLAUSE_STARTERS = {"and", "then", "but", "or", "so", "robot", "please", "thanks", "thank", "now",
                    "ok", "because", "if", "when", "i", "you", "it", "we"}


def _until_clause_end(tokens: list[str]) -> list[str]:
    """Words up to the end of the clause. A comma ends it too, unless it only separates
    adjectives ("the red, shiny mug"): a short run of words that starts no new clause."""
    out: list[str] = []
    k = 0
    while k < len(tokens):
        token = tokens[k]
        if token in _PUNCT and token != ",":
            break
        if token == ",":
            end = next((j for j in range(k + 1, len(tokens)) if tokens[j] in _PUNCT), len(tokens))
            segment = tokens[k + 1:end]
            if (not out or not segment or len(segment) > 3 or end < len(tokens) and tokens[end] == ","
                    or segment[0] in _CLAUSE_STARTERS or segment[0] in _DETERMINERS
                    or not _strip_trailers(segment, keep_one=False) or _find_verb(segment)):
                break
            k += 1
            continue
        out.append(token)
        k += 1
    return out


def _learn_name(rest: list[str]) -> list[str]:
    """The name after a learn verb, past frames like "this object:", "how to grab the"."""
    # "watch me pick up the X", "learn how to grab the X", "show you how I hold the X"
    near = _find_verb(rest[:6], _PICK_PATTERNS)
    if near and all(t in {"me", "how", "to", "i", "as", "while", "you", "the", "way", "will", "can"}
                    for t in rest[: near[0]]):
        rest = rest[near[0] + near[1]:]
    # "learn this: X", "remember this, it's an X", "learn the new object called X"
    k = 0
    while k < len(rest) and (rest[k] in _DETERMINERS or rest[k] in _NAMING_NOUNS):
        k += 1
    framed = rest[k:]
    if k and framed and framed[0] in _PUNCT:
        rest = framed[1:]
    elif k and framed and any(tuple(framed[: len(p)]) == p for p in _NAME_INTRODUCERS):
        rest = framed
    elif k and framed and rest[k - 1] in _NAMING_NOUNS - {"new", "one"}:
        rest = framed  # "learn the object hammer"
    rest = _strip_prefix(rest, [(":",), (",",), ("-",)])
    rest = _strip_prefix(rest, _NAME_INTRODUCERS + [("this", "is"), ("what",), ("that", "is")])
    return rest


def _object_phrase(tokens: list[str], verb_end: int, intent: str) -> list[str]:
    rest = tokens[verb_end:]
    if intent == LEARN:
        rest = _learn_name(rest)
    else:
        # "bring me the X", "hand it over", "give us a spoon"
        # "bring me the X", "hand it over", "give us a spoon", "get to the X" (a common mishearing)
        rest = _strip_prefix(rest, [(w,) for w in ("me", "us", "him", "her", "them", "over", "to")])
    rest = _until_clause_end(rest)
    rest = _strip_trailers(rest)
    rest = _strip_determiners(rest)
    rest = _cut_place_phrase(rest)
    rest = _strip_trailers(rest)
    rest = _strip_determiners(rest)
    if len(rest) == 1 and (rest[0] in _RECIPIENTS or rest[0] in _DETERMINERS or rest[0] in _NAMING_NOUNS):
        return []  # "pick it up", "learn this"
    return rest


# ---- answers to a question ------------------------------------------------------------------

YES, NO = "yes", "no"
_YES_WORDS = {"yes", "yeah", "yep", "yup", "yea", "correct", "right", "exactly", "sure", "affirmative", "ok",
              "indeed", "absolutely", "definitely", "true"}
_NO_WORDS = {"no", "nope", "nah", "not", "wrong", "incorrect", "negative", "never", "false"}


def parse_answer(text: str) -> str:
    """YES or NO for an answer to a yes/no question ("yes, that's right", "no, it is not"), or
    "" when it is neither. A negation anywhere wins: "that's not right" is a no."""
    tokens = set(tokenize(text))
    if tokens & _NO_WORDS:
        return NO
    if tokens & _YES_WORDS:
        return YES
    return ""


# ---- the parser -------------------------------------------------------------------------------


def parse_command(text: str) -> Command:
    """The intent and object phrase of one transcript."""
    tokens = tokenize(text)
    found = _find_verb(tokens)
    if found is None:
        return Command(UNKNOWN, "", text, reason="no learn or pick verb in the sentence")
    i, n, pattern = found
    clause_start = max([k + 1 for k in range(i) if tokens[k] in _CLAUSE_END], default=0)
    before = tokens[clause_start:i]
    if any(t in _NEGATIONS for t in before):
        return Command(UNKNOWN, "", text, verb=pattern.name, reason="the command is negated")
    said = tuple(tokens[i:i + n])
    words = _object_phrase(tokens, i + n, pattern.intent)
    if words and words[0] in said:  # the verb said again: "remember, remember the duck"
        while words and words[0] in said:
            words = words[1:]
        words = _strip_determiners(words)
    if all(w in _NOT_A_NAME for w in words):
        return Command(pattern.intent, "", text, verb=pattern.name, verb_words=said, reason="no object named")
    return Command(pattern.intent, " ".join(words), text, verb=pattern.name, verb_words=said)
