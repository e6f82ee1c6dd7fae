"""The imitation main job (`graspdiagram demo`): the simulated person teaches objects by voice and
demonstration, tidies them into clutter with others, and asks for each by voice, the first one
taught among them (no forgetting), all in one imitation diagram simulated for the whole run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspdiagram.harness.imitation_session import ImitationSession, RequestRow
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


def _seconds(value) -> str:
    return "-" if value is None else f"{value:.1f}"


def results_table(rows: list[RequestRow]) -> str:
    """One line a request, the columns the imitation bench reports: what was asked and heard, the
    outcome, what the judge saw lifted, the grip error, the simulated seconds from the end of the
    utterance to heard / located / lifted and held, and the robot's latency (simulated time +
    the compute time of speech, segmentation, matching and planning)."""
    head = (f"{'request':24s} {'heard':30s} {'result':10s} {'picked':12s} {'grip err':>9s} {'heard':>6s} "
            f"{'found':>6s} {'lifted':>6s} {'robot':>6s}")
    lines = [head, "-" * len(head)]
    for r in rows:
        what = f"{r.intent} {r.name}"
        err = "-" if r.grip_error_cm is None else f"{r.grip_error_cm:.1f}/{r.grip_angle_deg or 0:.0f}"
        ok = "ok" if r.success else (r.result if not r.harness_error else "harness")
        lines.append(f"{what[:24]:24s} {r.heard[:30]:30s} {ok[:10]:10s} {(r.picked or '-')[:12]:12s} {err:>9s} "
                     f"{_seconds(r.phases.get('heard')):>6s} {_seconds(r.phases.get('located')):>6s} "
                     f"{_seconds(r.phases.get('lifted_and_held')):>6s} {_seconds(r.request_to_lift_robot_seconds):>6s}")
    lines.append("grip err: cm / deg from the person's pinch; heard, found, lifted: simulated s from the end of "
                 "the utterance; robot: lifted + the compute time (s), a robot's latency")
    for r in rows:
        if not r.success:
            lines.append(f"  {r.intent} {r.name}: {r.harness_error or r.judge or r.message}")
    return "\n".join(lines)
