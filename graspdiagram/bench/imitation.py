"""`graspdiagram bench imitation`: teach N objects by voice and demonstration, then T spoken pick
requests on cluttered layouts, all in ONE imitation diagram simulated for the whole run.

Each trial the simulated person tidies the table into a seeded layout of `clutter` objects
(the target, learned ones and unlearned ones; touching and laid on one another), then asks for
the target by voice. A trial succeeds when the target, and no other object, is up in the gripper
when the robot reports it holds it. Grip error: the gripper's grasp point against the person's
demonstrated pinch point, both in the object's true frame. Timings are wall clock on this
machine: learn (the registration's computation), locate (segmentation and CP-CVV matching over
every view of a request) and request-to-lift (end of the spoken request to the object lifted
and held, everything included).

With --hwsim-process the objects are taught as above, then the same trials run with the
imitation diagram on the hardware station against graspdiagram hwsim in a child process, in
real time: the layouts are put down and the picks judged over hwsim's world channel, and hwsim's
own real-time report goes into the JSON (`hwsim`).
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from graspdiagram.atomic import replacing
from graspdiagram.bench.common import machine_info, median
from graspdiagram.bench.sets import Chosen, imitation_sets
from graspdiagram.hwsim.process import hwsim_process, rehearsal_scenario
from graspdiagram.hwsim.world import RemoteWorld
from graspdiagram.imitation.diagram import ImitationConfig, Models, Voice, build_imitation_diagram
from graspdiagram.imitation.session import ImitationSession, RequestRow, SessionConfig
from graspdiagram.imitation.tables import HwsimProcessTable
from graspdiagram.scenario import ObjectPlacement, Pose, Scenario, TableConfig
from graspdiagram.simulated.hand import hand_model_path
from graspdiagram.simulated.person import PersonConfig, SimulatedPerson, aside_poses
from graspdiagram.simulated.voice import PersonVoice, VoiceMode
from graspdiagram.station.hardware.bus import make_lcm
from graspdiagram.station.objects import object_info

SETS_BY_NAME = imitation_sets()
SETS = tuple(s.set for s in SETS_BY_NAME.values())


@dataclass(frozen=True)
class ImitationBenchConfig:
    trials: int = 100
    clutter: int = 5  # objects on the table per trial (the target among them)
    unlearned: int = 3  # objects never taught that share the table (distractors)
    voice: VoiceMode = VoiceMode.CLIPS
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    session: SessionConfig = field(default_factory=SessionConfig)
    person: PersonConfig = field(default_factory=PersonConfig)


class TimedCalls:
    """Wraps a model object; sums the wall time of the named methods' calls."""

    def __init__(self, inner, methods: tuple[str, ...]):
        self._inner, self._methods, self.seconds = inner, methods, 0.0

    def __getattr__(self, name):
        value = getattr(self._inner, name)
        if name not in self._methods:
            return value

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return value(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start
        return timed


def _instances(models: list[str]) -> list[str]:
    return [object_info(m).name for m in models]


# Room for the objects set aside beyond the arm's views (simulated/person.py's aside lanes).
BENCH_TABLE = TableConfig(size=[1.6, 1.8, 0.05], center_xy=[0.45, 0.0])


def bench_scenario(base: Scenario, models: list[str]) -> Scenario:
    """The base scenario's arm and Drake configs with a table large enough to set the objects
    aside on, where they start."""
    names = _instances(models)
    table = dataclasses.replace(base.table, size=BENCH_TABLE.size, center_xy=BENCH_TABLE.center_xy)
    aside = aside_poses(dict(zip(names, models)))
    placements = []
    for model, name in zip(models, names):
        X = aside[name]
        rpy = np.degrees(X.rotation().ToRollPitchYaw().vector()).tolist()
        placements.append(ObjectPlacement(model, name, Pose(X.translation().tolist(), rpy)))
    return dataclasses.replace(base, objects=placements, table=table)


def run_imitation_bench(base: Scenario, chosen: Chosen, learned: int, models: Models,
                        config: ImitationBenchConfig, manifest=None, synthesize=None,
                        progress: bool = True, plot: Path | None = None, hwsim_picks: bool = False) -> dict:
    """Teaches the first `learned` of chosen.objects (in a seeded order), then chosen.seeds trials.
    `models` holds the loaded models (their store empty); segmenter and cpcvv are timed here.
    hwsim_picks: the picks run on the hardware station against graspdiagram hwsim in another
    process (in real time; the objects are taught in simulation first, as hwsim has no person)."""
    rng = np.random.default_rng(chosen.seeds.start)
    objects = list(chosen.objects)
    order = [objects[i] for i in rng.permutation(len(objects))][:learned + config.unlearned]
    scenario = bench_scenario(base, order)
    segmenter = TimedCalls(models.segmenter, ("segment",))
    cpcvv = TimedCalls(models.cpcvv, ("match", "support_features"))
    timed = dataclasses.replace(models, segmenter=segmenter, cpcvv=cpcvv)
    imitation = dataclasses.replace(config.imitation,
                                    voice=Voice.TEXT if config.voice is VoiceMode.TEXT else Voice.AUDIO)
    start_build = time.perf_counter()
    built = build_imitation_diagram(scenario, timed, imitation, hand_model_file=str(hand_model_path()))
    person = SimulatedPerson(built.station, built.hand_model, scenario.placement.workspace,
                             PersonVoice(config.voice, manifest=manifest, synthesize=synthesize), config.person)
    session = ImitationSession(built, scenario, person, config.session)
    build_s = time.perf_counter() - start_build
    instances = _instances(order)
    teach = instances[:learned]
    rows: list[dict] = []
    bar = tqdm(total=len(teach) + len(chosen.seeds), desc=f"imitation {base.arm}", disable=not progress)
    known: list[str] = []
    diverged = []
    for instance in teach:
        why = session.arrange(person.teach_layout(instance, rng))
        if why:
            diverged.append({"teaching": instance, "why": why})
        before = segmenter.seconds
        row = session.learn(instance)
        rows.append({**row.as_dict(), "seed": None, "learn_seconds": _learn_seconds(row),
                     "segment_seconds": segmenter.seconds - before})
        if row.success:
            known.append(instance)
        bar.update()
    wall_trials = time.perf_counter()
    trials = Trials(chosen.seeds, known, instances, person, config.clutter, segmenter, cpcvv, bar)
    hwsim = None
    if hwsim_picks:
        rehearsed = rehearsal_scenario(scenario)
        with hwsim_process(rehearsed) as child:
            picks = hwsim_process_session(rehearsed, timed, imitation, person, config.session)
            picks.demonstrated = dict(session.demonstrated)
            picks.start()
            trials.run(picks, rows, diverged)
        hwsim = child.report
    else:
        trials.run(session, rows, diverged)
    bar.close()
    report = summarize(rows, base.arm, chosen, learned, config)
    report["station"] = (HWSIM_PROCESS_STATION if hwsim_picks else "simulated")
    if hwsim is not None:  # how well hwsim kept real time beside the diagram
        report["hwsim"] = {**hwsim, "windows_behind_count": len(hwsim["windows_behind"])}
    report["layouts_diverged"] = diverged
    report.update(build_seconds=build_s, trials_wall_seconds=time.perf_counter() - wall_trials,
                  machine=machine_info(), load_average=os.getloadavg())
    if plot is not None:
        write_plot(report, plot)
        report["plot"] = str(plot)
    return report


HWSIM_PROCESS_STATION = "hardware station against hwsim in another process over LCM (objects taught in simulation)"


def hwsim_process_session(scenario: Scenario, models: Models, config: ImitationConfig, person: SimulatedPerson,
                          session: SessionConfig) -> ImitationSession:
    """The imitation diagram on the hardware station, on the scenario's bus, at the table of a
    graspdiagram hwsim on that bus (started with the same scenario)."""
    lcm = make_lcm(scenario.hardware)
    built = build_imitation_diagram(scenario, models, config, hardware=True, lcm=lcm)
    table = HwsimProcessTable(RemoteWorld(lcm), list(person.models))
    return ImitationSession(built, scenario, person, session, table=table)


@dataclass
class Trials:
    """The bench's pick trials, one per seed: a seeded target among the known objects and a
    seeded cluttered layout of it and others; run on a session (its table)."""

    seeds: range
    known: list[str]
    instances: list[str]
    person: SimulatedPerson
    clutter: int
    segmenter: TimedCalls
    cpcvv: TimedCalls
    bar: tqdm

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
                self.bar.update()
                continue
            before = self.segmenter.seconds + self.cpcvv.seconds
            row = session.pick(target)
            locate = self.segmenter.seconds + self.cpcvv.seconds - before
            rows.append({**row.as_dict(), "seed": seed, "locate_seconds": locate, "on_table": on_table,
                         "stacked": list(layout.stacked)})
            self.bar.update()


def _learn_seconds(row: RequestRow) -> float | None:
    compute = [s["compute_s"] for s in row.steps if s["step"] == "register"]
    return compute[0] if compute else None


def _quantile(values, q: float) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.quantile(values, q)) if values else None


def summarize(rows: list[dict], arm: str, chosen: Chosen, learned: int, config: ImitationBenchConfig) -> dict:
    learns = [r for r in rows if r["intent"] == "learn"]
    picks = [r for r in rows if r["intent"] == "pick"]
    ok = [r for r in picks if r["success"]]
    confusions: dict[str, Counter] = defaultdict(Counter)
    per_object: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for r in picks:
        confusions[r["instance"]][r["picked"] or "none"] += 1
        per_object[r["instance"]][0] += int(r["success"])
        per_object[r["instance"]][1] += 1
    failures = Counter(r["result"] + (": " + r["message"].split(":")[0] if not r["success"] else "")
                       for r in picks if not r["success"])
    return {
        "bench": "imitation", "arm": arm, "set": chosen.set.as_json(),
        "voice": config.voice.value, "clutter": config.clutter,
        "objects": list(chosen.objects), "learned_requested": learned,
        "learned": sum(r["success"] for r in learns),
        "trials": len(picks),
        "success_rate": len(ok) / len(picks) if picks else None,
        "grip_error_cm_median": median(r["grip_error_cm"] for r in ok),
        "grip_error_cm_p90": _quantile([r["grip_error_cm"] for r in ok], 0.9),
        "learn_seconds_median": median(r["learn_seconds"] for r in learns),
        "locate_seconds_median": median(r["locate_seconds"] for r in picks),
        "request_to_lift_seconds_median": median(r["wall_seconds"] for r in ok),
        "scans_per_request": float(np.mean([r["scans"] for r in picks])) if picks else None,
        "confusions": {k: dict(v) for k, v in confusions.items()},
        "per_object_success": {k: {"success": v[0], "trials": v[1]} for k, v in sorted(per_object.items())},
        "failures": dict(failures.most_common()),
        "rows": rows,
    }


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
