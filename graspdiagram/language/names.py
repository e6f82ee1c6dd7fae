"""When two object names are the same name: case, punctuation, spaces, articles and a plural aside.

One rule for every check that compares a name heard or stored with the name a person said (a
learn stored under the spoken name; the request a robot acted on against the one asked)."""

from __future__ import annotations

from graspdiagram.language.object_vocabulary import normalise_name

ARTICLES = frozenset({"a", "an", "the", "this", "that", "my", "some"})


def _singular(word: str) -> str:
    for plural, single in (("ies", "y"), ("ches", "ch"), ("shes", "sh"), ("xes", "x"), ("ses", "s")):
        if word.endswith(plural) and len(word) > len(plural) + 1:
            return word[: -len(plural)] + single
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        return word[:-1]
    return word


def name_key(name: str) -> str:
    """"The Red Markers!" -> "redmarker": lower case, letters and digits, no leading article,
    the last word singular, the words run together ("clothes pin" is "clothespin")."""
    words = normalise_name(name).split()
    while words and words[0] in ARTICLES:
        words = words[1:]
    if words:
        words[-1] = _singular(words[-1])
    return "".join(words)


def same_name(a: str, b: str) -> bool:
    return name_key(a) == name_key(b)
