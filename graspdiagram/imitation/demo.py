"""The imitation main job (`graspdiagram demo`): the simulated person teaches objects by voice and
demonstration, tidies them into clutter with others, and asks for each by voice, the first one
taught among them (no forgetting), all in one imitation diagram simulated for the whole run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspdiagram.imitation.session import ImitationSession, RequestRow
from graspdiagram.language.audio import load_audio
from graspdiagram.simulated.person import SimulatedPerson


@dataclass(frozen=True)
class DemoScript:
    teach: tuple[str, ...] = ("mug", "banana", "toy_car")  # instances, taught in this order
    distractors: tuple[str, ...] = ("small_box", "screwdriver")  # never taught, share the table
    seed: int = 0
    recordings: tuple[str, ...] = field(default_factory=tuple)  # --say: extra spoken picks (WAV paths)

    @property
    def objects(self) -> tuple[str, ...]:
        return self.teach + self.distractors

    @property
    def asks(self) -> tuple[str, ...]:
        """Each taught object once, the first taught last (learned earliest, asked latest)."""
        return self.teach[1:] + self.teach[:1]


def run_demo_script(session: ImitationSession, person: SimulatedPerson, script: DemoScript,
                    say=print) -> list[RequestRow]:
    rng = np.random.default_rng(script.seed)
    rows = []
    for instance in script.teach:
        say(f"teaching {person.spoken_name(instance)!r} ...")
        session.arrange(person.teach_layout(instance, rng))
        rows.append(session.learn(instance))
        say(f"  {rows[-1].result}: {rows[-1].message}")
    session.arrange(person.clutter_layout(list(script.objects), rng))
    for instance in script.asks:
        say(f"asking for {person.spoken_name(instance)!r} ...")
        rows.append(session.pick(instance))
        say(f"  {rows[-1].result}: {rows[-1].message}")
        session.arrange(person.clutter_layout(list(script.objects), rng))
    for path in script.recordings:
        say(f"playing your recording {path} ...")
        rows.append(session.say(load_audio(path), source=str(path)))
        say(f"  {rows[-1].result}: {rows[-1].message}")
    return rows


def results_table(rows: list[RequestRow]) -> str:
    head = f"{'request':28s} {'heard':34s} {'result':10s} {'picked':12s} {'grip err':>8s} {'s to lift':>9s}"
    lines = [head, "-" * len(head)]
    for r in rows:
        what = f"{r.intent} {r.name}"
        err = "-" if r.grip_error_cm is None else f"{r.grip_error_cm:.2f} cm"
        lift = f"{r.wall_seconds:.1f}" if r.intent == "pick" and r.success else "-"
        ok = "ok" if r.success else r.result
        lines.append(f"{what[:28]:28s} {r.heard[:34]:34s} {ok:10s} {(r.picked or '-')[:12]:12s} {err:>8s} {lift:>9s}")
    return "\n".join(lines)
