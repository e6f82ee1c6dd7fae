"""Pronunciation keys: how a name sounds (phonemes), and how alike two names sound.

A learned name is kept as it was heard ("metro gnome") together with a pronunciation key, so
that a later request for the same spoken name finds the object even when the recognizer spells
it otherwise ("metronome"): the request's object phrase is compared with the stored keys by a
weighted phoneme edit distance (`sound_similarity`), beside the sentence-embedding match.

Phonemes come from eSpeak NG's English rules and dictionary, in its ASCII phoneme mnemonics
(`espeak-ng -x`): in-process through the library that the `espeakng-loader` wheel ships (a
dependency; no system package needed, 0.1 ms a name), else the `espeak-ng` program where one is
installed, else a crude spelling key (`letters`: lower-case letters with a few English spelling
rules), so that the robot still works without either. A key says which of these made it
(`METHOD:phonemes|phonemes...`); keys of another method are remade from the stored name.

A key holds one variant per reading: the name as stored first, then other spellings heard for
it in the same utterances (the recognizer's n-best readings of the object), so that a request
that the recognizer spells like any of them is found.
"""

from __future__ import annotations

import ctypes
import functools
import re
import shutil
import subprocess
import threading
from typing import Iterable, Sequence

VOICE = "en-us"
# Two names sound alike (the same name, as a person would judge it) from this similarity on:
# chosen on the voice bench's development set (docs/results/2026-12-20/voice.md).
SOUNDS_LIKE = 0.75

_LOCK = threading.Lock()
_LIB = None  # the espeak-ng library, once loaded (False: not available)


def _library():
    global _LIB
    if _LIB is None:
        _LIB = False
        try:
            import espeakng_loader  # the wheel's shared library and data folder
        except ImportError:
            return None
        try:
            lib = ctypes.CDLL(espeakng_loader.get_library_path())
            lib.espeak_Initialize.restype = ctypes.c_int
            lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
            if lib.espeak_Initialize(0x02, 0, espeakng_loader.get_data_path().encode(), 0) <= 0:  # synchronous, no audio
                return None
            lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
            if lib.espeak_SetVoiceByName(VOICE.encode()) != 0:
                return None
            lib.espeak_TextToPhonemes.restype = ctypes.c_char_p
            lib.espeak_TextToPhonemes.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.c_int, ctypes.c_int]
        except (OSError, AttributeError, RuntimeError):
            return None
        _LIB = lib
    return _LIB or None


def method() -> str:
    """Which phonemizer this process uses: "espeak" (library or program) or "letters"."""
    with _LOCK:
        if _library() is not None:
            return "espeak"
    return "espeak" if shutil.which("espeak-ng") else "letters"


def _clean(text: str) -> str:
    return " ".join(re.findall(r"[a-z0-9']+", text.lower()))


@functools.lru_cache(maxsize=8192)
def phonemes(text: str) -> str:
    """The phonemes of `text` (eSpeak's ASCII mnemonics, stress marks kept; "" for no words)."""
    text = _clean(text)
    if not text:
        return ""
    with _LOCK:
        lib = _library()
        if lib is not None:
            buf = ctypes.create_string_buffer(text.encode())
            pointer = ctypes.c_void_p(ctypes.addressof(buf))
            out = []
            while pointer.value:
                said = lib.espeak_TextToPhonemes(ctypes.byref(pointer), 1, 0)  # UTF-8 in, ASCII phonemes out
                if said:
                    out.append(said.decode("ascii", "replace").strip())
            return " ".join(o for o in out if o)
    exe = shutil.which("espeak-ng")
    if exe is not None:
        result = subprocess.run([exe, "-q", "-x", "-v", VOICE, text], capture_output=True, text=True)
        if result.returncode == 0:
            return " ".join(result.stdout.split())
    return letters_key(text)


def letters_key(text: str) -> str:
    """A spelling key for when no phonemizer is installed: letters, with a few English rules."""
    s = re.sub(r"[^a-z ]", "", text.lower())
    for a, b in (("ph", "f"), ("ck", "k"), ("gn", "n"), ("kn", "n"), ("wh", "w"), ("wr", "r"), ("qu", "kw"),
                 ("sch", "sk"), ("ch", "C"), ("sh", "S"), ("th", "T"), ("x", "ks")):
        s = s.replace(a, b)
    s = re.sub(r"c(?=[eiy])", "s", s).replace("c", "k")
    s = re.sub(r"e\b", "", s)  # a silent final e
    s = re.sub(r"(.)\1+", r"\1", s)
    return s


# ---- keys -------------------------------------------------------------------------------------

KEY_SEPARATOR = "|"


def make_key(name: str, readings: Iterable[str] = ()) -> str:
    """The pronunciation key of a name as stored, with the other readings heard for it."""
    variants = [phonemes(n) for n in (name, *readings)]
    unique = list(dict.fromkeys(v for v in variants if v))
    return f"{method()}:{KEY_SEPARATOR.join(unique)}"


def key_variants(key: str, name: str = "") -> list[str]:
    """The phoneme strings of a key; a key made by another method (or none) is remade from `name`."""
    tag, _, body = (key or "").partition(":")
    if not body or tag != method():
        return [phonemes(name)] if name else []
    return [v for v in body.split(KEY_SEPARATOR) if v]


# ---- similarity -------------------------------------------------------------------------------

_VOWELS = frozenset("aeiouAEIOUV@3&y0")
_CLOSE_CONSONANTS = [set("pb"), set("td"), set("kg"), set("fv"), set("sz"), set("TD"), set("SZ"), set("mn"),
                     set("lr"), set("tT"), set("dD"), set("wv")]


def _units(p: str) -> str:
    """Phonemes without stress, length and word marks: what two readings of a name share."""
    return re.sub(r"[',#:%=_\-\s;!]", "", p)


def _substitution(a: str, b: str) -> float:
    if a == b:
        return 0.0
    if a in _VOWELS and b in _VOWELS:
        return 0.4
    if any(a in pair and b in pair for pair in _CLOSE_CONSONANTS):
        return 0.5
    return 1.0


def _indel(a: str) -> float:
    return 0.5 if a in _VOWELS else 1.0


@functools.lru_cache(maxsize=65536)
def phoneme_similarity(a: str, b: str) -> float:
    """1 - weighted edit distance / the longer one's weight, over phoneme strings (0..1): vowel
    for vowel and close consonants (voicing, m/n, l/r) cost less than other changes."""
    x, y = _units(a), _units(b)
    if not x or not y:
        return 0.0
    if x == y:
        return 1.0
    previous = [0.0]
    for ch in y:
        previous.append(previous[-1] + _indel(ch))
    for ca in x:
        current = [previous[0] + _indel(ca)]
        for j, cb in enumerate(y, 1):
            current.append(min(previous[j] + _indel(ca), current[j - 1] + _indel(cb),
                               previous[j - 1] + _substitution(ca, cb)))
        previous = current
    scale = max(sum(map(_indel, x)), sum(map(_indel, y)))
    return max(0.0, 1.0 - previous[-1] / scale)


def sound_similarity(a: str, b: str) -> float:
    """How alike two names sound (0..1), from their phonemes."""
    return phoneme_similarity(phonemes(a), phonemes(b))


def key_similarity(phrase: str, key: str, name: str = "") -> float:
    """How alike a heard phrase sounds to a stored name: its best variant."""
    heard = phonemes(phrase)
    return max((phoneme_similarity(heard, v) for v in key_variants(key, name)), default=0.0)


def sounds_like(a: str, b: str, threshold: float = SOUNDS_LIKE) -> bool:
    """Whether a person would take name `a` for name `b` (the simulated person's judgement)."""
    return sound_similarity(a, b) >= threshold


def best_by_sound(phrase: str, names: Sequence[str], keys: Sequence[str] = ()) -> list[tuple[float, int]]:
    """(similarity, index) of each name by how alike it sounds to `phrase`, best first."""
    keys = list(keys) + [""] * (len(names) - len(keys))
    scored = [(key_similarity(phrase, k, n), i) for i, (n, k) in enumerate(zip(names, keys))]
    return sorted(scored, key=lambda s: -s[0])


__all__ = ["SOUNDS_LIKE", "method", "phonemes", "letters_key", "make_key", "key_variants",
           "phoneme_similarity", "sound_similarity", "key_similarity", "sounds_like", "best_by_sound"]
