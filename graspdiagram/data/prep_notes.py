"""What preparing a user's model file changed or ignored, and the one warning line that says so."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Note:
    """One change: `action` is a past-tense verb ("ignored", "added", "converted", ...), `what`
    the thing it applies to, as a user reads it ("the missing material file x.mtl")."""

    action: str
    what: str


def warning_line(name: str, notes: list[Note]) -> str | None:
    """ "warning: model NAME: ignored A, B; added C", or None when nothing was changed.

    Notes are grouped by action in the order they first occur; repeats are dropped.
    """
    groups: dict[str, list[str]] = {}
    for note in notes:
        whats = groups.setdefault(note.action, [])
        if note.what not in whats:
            whats.append(note.what)
    if not groups:
        return None
    return f"warning: model {name}: " + "; ".join(f"{a} {', '.join(w)}" for a, w in groups.items())
