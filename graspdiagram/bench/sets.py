"""Which data a benchmark ran on, and whether that data may choose settings (docs/evaluation.md).

Every bench names its set in its JSON (`"set": {...}`) and prints one line saying what the set
is for: a *development* set chooses settings (thresholds, epochs, vocabularies, scan poses); an
*evaluation* set only reports, once per shipped change. Data a user brings is *external*: the
bench reports on it and claims nothing about how it was used.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal, Sequence

from graspdiagram.errors import GraspDiagramError

Role = Literal["development", "evaluation", "external"]

ROLE_MEANING: dict[str, str] = {
    "development": "development set: chooses settings",
    "evaluation": "evaluation set: reports only, run once per shipped change",
    "external": "data outside the project's sets: reports only",
}


@dataclass(frozen=True)
class BenchSet:
    """One named set of one benchmark."""

    bench: str  # the `graspdiagram bench WHAT` it belongs to
    name: str
    role: Role
    what: str  # one line: where the data comes from

    def announce(self) -> str:
        return f"set: {self.bench}/{self.name} ({ROLE_MEANING[self.role]}): {self.what}"

    def as_json(self) -> dict:
        return asdict(self)


def external_set(bench: str, name: str, what: str) -> BenchSet:
    """A set the project does not know (a user's folder)."""
    return BenchSet(bench, name, "external", what)


@dataclass(frozen=True)
class SeedRange:
    """The seeds a set owns: first..last (last None: no end). `--seed` counts from `first`."""

    first: int
    last: int | None = None

    def take(self, offset: int, count: int = 1) -> range:
        """`count` consecutive seeds from `offset` within the range, or an error before any work."""
        n = max(count, 1)
        top = "" if self.last is None else f" to {self.last - self.first - n + 1}"
        if offset < 0 or (self.last is not None and self.first + offset + n - 1 > self.last):
            raise GraspDiagramError(
                f"--seed {offset} with {n} seed(s) leaves the set's seeds "
                f"{self.first}..{'' if self.last is None else self.last}",
                f"pass --seed from 0{top} (it counts from the set's first seed {self.first}), fewer "
                "trials, or the other --set")
        return range(self.first + offset, self.first + offset + count)

    def describe(self) -> str:
        return f"seeds {self.first}-{self.last}" if self.last is not None else f"seeds from {self.first}"


@dataclass(frozen=True)
class SeededSet:
    """A set of a simulation bench: its seeds and, where it has them, its objects."""

    set: BenchSet
    seeds: SeedRange
    objects: tuple[str, ...] = ()


@dataclass(frozen=True)
class Chosen:
    """What a bench run uses: the set it reports under, its seeds and its objects."""

    set: BenchSet
    seeds: range
    objects: tuple[str, ...]


def _listed(names: Sequence[str], shown: int = 6) -> str:
    """The names, or for a long list the first few and how many more (a folder of 1000 models)."""
    if len(names) <= shown:
        return ", ".join(names)
    return f"{', '.join(names[:shown])} and {len(names) - shown} more"


def choose_set(sets: dict[str, SeededSet], name: str, offset: int, count: int,
               user_objects: list[str] | tuple[str, ...] | None = None,
               set_objects: tuple[str, ...] | None = None) -> Chosen:
    """The set's seeds from `offset` (count of them) and the objects the bench uses of it
    (`set_objects`, default all); objects a user names instead make the set external."""
    if name not in sets:
        raise GraspDiagramError(f"unknown set {name!r}", f"pass --set {' or '.join(sets)}")
    chosen = sets[name]
    seeds = chosen.seeds.take(offset, count)
    if not user_objects:
        return Chosen(chosen.set, seeds, chosen.objects if set_objects is None else tuple(set_objects))
    what = f"objects chosen by the user ({_listed(user_objects)}), {chosen.seeds.describe()}"
    return Chosen(external_set(chosen.set.bench, "external", what), seeds, tuple(user_objects))


# The grasp benches' objects (docs/evaluation.md): the servo, the training and the scripted pick
# were developed on GRASP_DEV_OBJECTS; the other shipped objects only report.
GRASP_DEV_OBJECTS = ("small_box", "mug", "screwdriver", "toy_car", "banana")
GRASP_EVAL_OBJECTS = ("battery", "bottle", "brush", "clothes_peg", "cup", "duck_toy", "marker_blue",
                      "marker_red", "screw_long", "screw_short", "spoon", "tape_roll", "wood_block")
# Every seed run before the sets were named (0 for the grasp benches, 1000-1049 for registration)
# lies in the development range.
DEV_SEEDS = SeedRange(0, 4999)
EVAL_SEEDS = SeedRange(5000)


def grasp_sets(bench: str) -> dict[str, SeededSet]:
    """The dev and eval sets of one grasp bench (single-demo, single-demo-training, station)."""
    return {
        "dev": SeededSet(BenchSet(bench, "dev", "development",
                                  f"{DEV_SEEDS.describe()}, objects {', '.join(GRASP_DEV_OBJECTS)}"),
                         DEV_SEEDS, GRASP_DEV_OBJECTS),
        "eval": SeededSet(BenchSet(bench, "eval", "evaluation",
                                   f"{EVAL_SEEDS.describe()}, objects {', '.join(GRASP_EVAL_OBJECTS)}"),
                          EVAL_SEEDS, GRASP_EVAL_OBJECTS),
    }


def imitation_sets() -> dict[str, SeededSet]:
    """The dev and eval sets of `bench imitation` (the grasp benches' objects and seeds)."""
    return {name: SeededSet(BenchSet("imitation", s.set.name, s.set.role, s.set.what), s.seeds, s.objects)
            for name, s in grasp_sets("imitation").items()}


def registration_sets() -> dict[str, SeededSet]:
    """The dev and eval sets of `bench registration`."""
    return {
        "dev": SeededSet(BenchSet("registration", "dev", "development",
                                  f"cluttered household scenes, {DEV_SEEDS.describe()}"), DEV_SEEDS),
        "eval": SeededSet(BenchSet("registration", "eval", "evaluation",
                                   f"cluttered scenes {EVAL_SEEDS.describe()}, household objects and random_urdfs"),
                          EVAL_SEEDS),
    }
