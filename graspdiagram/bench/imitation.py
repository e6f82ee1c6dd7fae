"""`graspdiagram bench imitation`: teach N objects by voice and demonstration, then T spoken pick
requests on cluttered layouts, all in ONE imitation diagram simulated for the whole run.

Each trial the simulated person tidies the table into a seeded layout of `clutter` objects
(the target, learned ones and `unlearned` distractors never taught; touching and laid on one
another), then asks for the target by voice. Every request is judged by station/grasp_check.py
(the judge of every bench): a pick succeeds when the target was lifted 5 cm and held 1 s and no
other object was lifted with it or knocked off the table; a learn when the object was stored
under the spoken name. Rows the harness failed (rows out of step, the person's hand never in
view, a layout that diverged) are counted apart, never as the robot's.

Timings per request (harness/imitation_session.py): simulated seconds from the end of the
utterance to heard, located, grasped and lifted-and-held; the compute time of speech,
segmentation, matching, registration and planning; their sum, the robot's latency on hardware
(`request_to_lift_robot_seconds`); and the wall time of this simulation run as fast as it goes
(`wall_seconds_simulation`: physics and rendering speed, not the robot's).

With --hwsim-process the objects are taught as above, then the same trials run with the
imitation diagram on the hardware station against graspdiagram hwsim in a child process, in
real time: the layouts are put down and the picks judged over hwsim's world channel, and hwsim's
own real-time report goes into the JSON (`hwsim`).
"""

from __future__ import annotations

import dataclasses
import sys
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from graspdiagram.atomic import replacing
from graspdiagram.bench.common import median
from graspdiagram.bench.sets import Chosen, imitation_sets
from graspdiagram.errors import GraspDiagramError
from graspdiagram.harness.imitation_session import ImitationSession, SessionConfig
from graspdiagram.harness.imitation_setup import simulated_imitation
from graspdiagram.harness.scenarios import instance_names, tabletop_scenario
from graspdiagram.harness.timing import ModelTimers
from graspdiagram.harness.world import HwsimProcessWorld
from graspdiagram.hwsim.process import hwsim_process, rehearsal_scenario
from graspdiagram.hwsim.world import RemoteWorld
from graspdiagram.imitation.diagram import ImitationConfig, Models, Voice, build_imitation_diagram
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.person import PersonConfig, SimulatedPerson
from graspdiagram.simulated.voice import PersonVoice, VoiceMode
from graspdiagram.station.hardware.bus import make_lcm

SETS_BY_NAME = imitation_sets()
SETS = tuple(s.set for s in SETS_BY_NAME.values())
HWSIM_PROCESS_STATION = "hardware station against hwsim in another process over LCM (objects taught in simulation)"


@dataclass(frozen=True)
class ImitationBenchConfig:
    trials: int = 100
    clutter: int = 5  # objects on the table per trial (the target among them)
    voice: VoiceMode = VoiceMode.CLIPS
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    session: SessionConfig = field(default_factory=SessionConfig)
    person: PersonConfig = field(default_factory=PersonConfig)


@dataclass(frozen=True)
class BenchObjects:
    """What the bench puts on the table: the models taught (in teaching order) and the
    distractors never taught."""

    taught: tuple[str, ...]
    unlearned: tuple[str, ...]

    @property
    def all(self) -> list[str]:
        return [*self.taught, *self.unlearned]


def bench_objects(chosen: Chosen, learned: int, unlearned: int, distractors: tuple[str, ...] = ()) -> BenchObjects:
    """The first `learned` of the set's objects in a seeded order are taught; the `unlearned`
    distractors are the set's other objects, then `distractors` (another set's objects, or a
    folder of the user's). Too few: refused with how to get enough."""
    rng = np.random.default_rng(chosen.seeds.start)
    objects = list(chosen.objects)
    order = [objects[i] for i in rng.permutation(len(objects))]
    taught, rest = order[:learned], order[learned:]
    pool = rest + [m for m in distractors if m not in order]
    if len(pool) < unlearned:
        raise GraspDiagramError(
            f"--unlearned {unlearned} needs {unlearned} objects that are not taught; the set "
            f"{chosen.set.name!r} has {len(objects)} and {len(taught)} are taught, "
            f"{len(pool)} left{' with the distractors given' if distractors else ''}",
            f"teach fewer (--objects {max(len(objects) - unlearned, 1)}), or add --distractors DIR "
            "(a folder of models that are in no set)")
    return BenchObjects(tuple(taught), tuple(pool[:unlearned]))


def run_imitation_bench(base: Scenario, chosen: Chosen, objects: BenchObjects, models: Models,
                        config: ImitationBenchConfig, voice: PersonVoice, progress: bool = True,
                        plot: Path | None = None, hwsim_picks: bool = False) -> dict:
    """Teaches objects.taught, then chosen.seeds trials with objects.unlearned on the table too.
    `models` holds the loaded models (their store empty). hwsim_picks: the picks run on the
    hardware station against graspdiagram hwsim in another process (in real time; the objects
    are taught in simulation first, as hwsim has no person)."""
    rng = np.random.default_rng(chosen.seeds.start)
    scenario = tabletop_scenario(base, objects.all)
    imitation = dataclasses.replace(config.imitation,
                                    voice=Voice.TEXT if config.voice is VoiceMode.TEXT else Voice.AUDIO)
    sim = simulated_imitation(scenario, models, voice, imitation, config.person, config.session)
    session, person = sim.session, sim.person
    instances = instance_names(objects.all)
    teach = instances[:len(objects.taught)]
    rows: list[dict] = []
    diverged = []
    bar = Progress(len(teach), len(chosen.seeds), f"imitation {base.arm}", progress)
    known: list[str] = []
    for instance in teach:
        why = session.arrange(person.teach_layout(instance, rng))
        if why:
            diverged.append({"teaching": instance, "why": why})
        row = session.learn(instance)
        rows.append({**row.as_dict(), "seed": None})
        if row.success:
            known.append(instance)
        bar.done(row.success, row.harness_error)
    trials = Trials(chosen.seeds, known, instances, person, config.clutter, bar)
    hwsim = None
    if hwsim_picks:
        rehearsed = rehearsal_scenario(scenario)
        with hwsim_process(rehearsed) as child:
            picks = hwsim_process_session(rehearsed, models, imitation, person, config.session, sim.timers)
            picks.demonstrated, picks.stored = dict(session.demonstrated), dict(session.stored)
            picks.start()
            picks.built.station.command_gaps.reset()  # the picks' commands, not the start-up's
            trials.run(picks, rows, diverged)
            control = picks.built.station.command_gaps.summary()
            faults = picks.built.station.faults.summary()
        hwsim = child.report
    else:
        trials.run(session, rows, diverged)
    bar.close()
    report = summarize(rows, base.arm, chosen, objects, config)
    report["station"] = HWSIM_PROCESS_STATION if hwsim_picks else "simulated"
    if hwsim is not None:  # how well hwsim kept real time beside the diagram, how evenly the arm was commanded
        report["hwsim"] = {**hwsim, "windows_behind_count": len(hwsim["windows_behind"])}
        report["control"] = control
        report["faults"] = faults  # each latched fault put down to the diagram (its own stall) or the peer
        report["relaxed_limits"] = rehearsed.hardware.rehearsal_age_floor > 0
    report["layouts_diverged"] = diverged
    if plot is not None:
        write_plot(report, plot)
        report["plot"] = str(plot)
    return report


def hwsim_process_session(scenario: Scenario, models: Models, config: ImitationConfig, person: SimulatedPerson,
                          session: SessionConfig, timers: ModelTimers) -> ImitationSession:
    """The imitation diagram on the hardware station, on the scenario's bus, in the world of a
    graspdiagram hwsim on that bus (started with the same scenario); `models` as timed for the
    simulated session (the same timers)."""
    lcm = make_lcm(scenario.hardware)
    timed = dataclasses.replace(models, recognizer=timers.speech or models.recognizer,
                                segmenter=timers.segmentation, cpcvv=timers.matching)
    built = build_imitation_diagram(scenario, timed, config, hardware=True, lcm=lcm)
    world = HwsimProcessWorld(RemoteWorld(lcm), list(person.models))
    return ImitationSession(built, scenario, person, session, world=world, timers=timers)


class Progress:
    """One bar for the bench: the learns, then the picks, with the running success; where the
    output is no terminal (a log), one line per request instead."""

    def __init__(self, learns: int, picks: int, desc: str, enabled: bool):
        self.terminal = enabled and sys.stderr.isatty()
        self.bar = tqdm(total=learns + picks, desc=desc, disable=not self.terminal, unit="request")
        self.lines = enabled and not self.terminal
        self.desc, self.total, self.n = desc, learns + picks, 0
        self.learns = learns
        self.counts = {"learn": [0, 0], "pick": [0, 0]}  # ok, done
        self.harness = 0

    def done(self, success: bool, harness_error: str = "") -> None:
        phase = "learn" if sum(self.counts["learn"][1:]) < self.learns else "pick"
        self.counts[phase][0] += int(success)
        self.counts[phase][1] += 1
        self.harness += int(bool(harness_error))
        ok, n = self.counts[phase]
        note = f"{phase}s {ok}/{n} ok" + (f", {self.harness} harness errors" if self.harness else "")
        self.bar.set_postfix_str(note, refresh=False)
        self.skip()
        if self.lines:
            print(f"{self.desc}: {self.n}/{self.total} requests, {note}", file=sys.stderr, flush=True)

    def skip(self) -> None:
        self.n += 1
        self.bar.update()

    def close(self) -> None:
        self.bar.close()


@dataclass
class Trials:
    """The bench's pick trials, one per seed: a seeded target among the known objects and a
    seeded cluttered layout of it and others; run on a session (its world)."""

    seeds: range
    known: list[str]
    instances: list[str]
    person: SimulatedPerson
    clutter: int
    bar: Progress

    def run(self, session: ImitationSession, rows: list[dict], diverged: list[dict]) -> None:
        for seed in self.seeds:
            trial_rng = np.random.default_rng(seed)
            if not self.known:
                break
            # a hardware fault of the trial before (its row says so) is reset, as a person would
            session.start()
            target = self.known[int(trial_rng.integers(len(self.known)))]
            others = [n for n in self.instances if n != target]
            k = min(self.clutter - 1, len(others))
            picked = [others[i] for i in trial_rng.choice(len(others), size=k, replace=False)]
            on_table = picked + [target]
            trial_rng.shuffle(on_table)
            layout = self.person.clutter_layout(on_table, trial_rng)
            why = session.arrange(layout)
            if why:  # the person's tidying, not the robot, failed: no trial (counted apart)
                diverged.append({"seed": seed, "why": why})
                self.bar.skip()
                continue
            row = session.pick(target)
            rows.append({**row.as_dict(), "seed": seed, "on_table": on_table, "stacked": list(layout.stacked)})
            self.bar.done(row.success, row.harness_error)


def _quantile(values, q: float) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.quantile(values, q)) if values else None


def _phase_medians(rows: list[dict]) -> dict:
    names = sorted({k for r in rows for k in r["phases"]})
    return {k: median(r["phases"].get(k) for r in rows) for k in names}


def _compute_medians(rows: list[dict]) -> dict:
    names = sorted({k for r in rows for k in r["compute_s"]})
    return {k: median(r["compute_s"].get(k) for r in rows) for k in names}


def summarize(rows: list[dict], arm: str, chosen: Chosen, objects: BenchObjects,
              config: ImitationBenchConfig) -> dict:
    learns = [r for r in rows if r["intent"] == "learn"]
    harness = [r for r in rows if r["harness_error"]]
    picks = [r for r in rows if r["intent"] == "pick" and not r["harness_error"]]
    ok = [r for r in picks if r["success"]]
    confusions: dict[str, Counter] = defaultdict(Counter)
    per_object: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for r in picks:
        confusions[r["instance"]][r["picked"] or "none"] += 1
        per_object[r["instance"]][0] += int(r["success"])
        per_object[r["instance"]][1] += 1
    failures = Counter(_failure(r) for r in picks if not r["success"])
    return {
        "bench": "imitation", "arm": arm, "set": chosen.set.as_json(),
        "voice": config.voice.value, "clutter": config.clutter,
        "objects": list(chosen.objects), "taught": list(objects.taught), "unlearned": list(objects.unlearned),
        "learned_requested": len(objects.taught),
        "learned": sum(r["success"] for r in learns),
        "learned_wrong_name": [{"spoken": r["name"], "stored": r["stored_name"]}
                               for r in learns if r["learned_wrong_name"]],
        "learn_failures": dict(Counter(_failure(r) for r in learns if not r["success"] and not r["harness_error"])),
        "harness_errors": [{"intent": r["intent"], "instance": r["instance"], "seed": r["seed"],
                            "error": r["harness_error"]} for r in harness],
        "trials": len(picks),
        "success_rate": len(ok) / len(picks) if picks else None,
        "grip_error_cm_median": median(r["grip_error_cm"] for r in ok),
        "grip_error_cm_p90": _quantile([r["grip_error_cm"] for r in ok], 0.9),
        "grip_angle_deg_median": median(r["grip_angle_deg"] for r in ok),
        "grip_angle_deg_p90": _quantile([r["grip_angle_deg"] for r in ok], 0.9),
        # simulated seconds from the end of the utterance to each phase (medians)
        "pick_phases_seconds_median": _phase_medians(picks),
        "learn_phases_seconds_median": _phase_medians(learns),
        # wall seconds of each step's computation (medians per request)
        "pick_compute_seconds_median": _compute_medians(picks),
        "learn_compute_seconds_median": _compute_medians(learns),
        # the robot's latency on hardware: simulated time to lifted and held + compute
        "request_to_lift_robot_seconds_median": median(r["request_to_lift_robot_seconds"] for r in ok),
        "wall_seconds_simulation_median": median(r["wall_seconds_simulation"] for r in picks),
        "scans_per_request": float(np.mean([r["scans"] for r in picks])) if picks else None,
        "confusions": {k: dict(v) for k, v in confusions.items()},
        "per_object_success": {k: {"success": v[0], "trials": v[1]} for k, v in sorted(per_object.items())},
        "failures": dict(failures.most_common()),
        "rows": rows,
    }


def _failure(row: dict) -> str:
    """A failed row's kind: the judge's verdict where the robot said done, else its outcome."""
    if row["intent"] == "learn" and row["learned_wrong_name"]:
        return "learned under another name"
    if row["acted_on_another"]:
        return f"heard another object's name ({row['acted_on']})"
    if row["result"] == "done" and row["judge"]:
        return f"done, but the judge: {row['judge'].split(':')[0]}"
    return row["result"] + (": " + row["message"].split(":")[0] if row["message"] else "")


def write_plot(report: dict, path: Path) -> None:
    """Confusion matrix (requested x picked) and per-object success, one PNG."""
    import matplotlib  # deferred: plots only, and pyplot costs seconds to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    requested = sorted(report["confusions"])
    picked = sorted({p for row in report["confusions"].values() for p in row} | set(requested))
    matrix = np.array([[report["confusions"][r].get(p, 0) for p in picked] for r in requested])
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1.3, 1]})
    if len(requested):
        a.imshow(matrix, cmap="Blues")
        for i in range(matrix.shape[0]):
            for j in range(matrix.shape[1]):
                if matrix[i, j]:
                    a.text(j, i, str(matrix[i, j]), ha="center", va="center", fontsize=8)
    a.set_xticks(range(len(picked)), picked, rotation=60, ha="right", fontsize=8)
    a.set_yticks(range(len(requested)), requested, fontsize=8)
    a.set_xlabel("picked")
    a.set_ylabel("requested")
    a.set_title("requested vs picked")
    names = list(report["per_object_success"])
    rates = [v["success"] / v["trials"] for v in report["per_object_success"].values()]
    b.barh(names, rates, color="tab:green")
    b.set_xlim(0, 1)
    b.set_xlabel("success rate")
    b.set_title(f"{report['arm']}: {report['success_rate'] or 0:.0%} of {report['trials']} picks "
                f"({report['set']['name']} set)")
    b.tick_params(axis="y", labelsize=8)
    fig.tight_layout()
    with replacing(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
