"""The run record every bench JSON carries (graspdiagram.bench.provenance): the checkout's
commit, the configuration as plain values, the scenario's hash, the machine's load."""

import dataclasses
import enum
import json
import subprocess

from graspdiagram.bench.provenance import REPO, RunRecord
from graspdiagram.scenario import Scenario


class Kind(enum.Enum):
    FAST = "fast"


@dataclasses.dataclass(frozen=True)
class Inner:
    kind: Kind = Kind.FAST
    sizes: tuple[int, ...] = (1, 2)


@dataclasses.dataclass(frozen=True)
class Outer:
    inner: Inner = Inner()
    rate: float = 0.5


def test_a_run_records_the_commit_the_config_and_the_machine():
    run = RunRecord().finish({"bench": Outer(), "seeds": range(3, 7)}, Scenario(), "my.yaml")
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()
    assert run["commit"] == head
    assert isinstance(run["dirty"], bool)
    assert run["config"] == {"bench": {"inner": {"kind": "fast", "sizes": [1, 2]}, "rate": 0.5}, "seeds": [3, 7]}
    assert run["scenario"]["file"] == "my.yaml" and "arm:" in run["scenario"]["yaml"]
    machine = run["machine"]
    assert machine["cpu_model"] and machine["cores"] >= 1
    assert len(machine["load_average_start"]) == 3 and len(machine["load_average_end"]) == 3
    assert run["libraries"]["drake"] and run["libraries"]["torch"]
    json.dumps(run)  # JSON-ready as it is


def test_the_scenario_hash_changes_with_the_scenario():
    record = RunRecord()
    panda = record.finish(scenario=Scenario(arm="panda"))["scenario"]["sha256"]
    assert record.finish(scenario=Scenario(arm="panda"))["scenario"]["sha256"] == panda
    assert record.finish(scenario=Scenario(arm="gen3"))["scenario"]["sha256"] != panda
    assert record.finish()["scenario"] is None


def test_the_commit_is_the_start_s_and_a_checkout_that_moved_on_is_said(monkeypatch):
    from graspdiagram.bench import provenance

    versions = iter([{"commit": "a" * 40, "dirty": False, "package_version": "0"},
                     {"commit": "b" * 40, "dirty": False, "package_version": "0"}])
    monkeypatch.setattr(provenance, "code_version", lambda: next(versions))
    record = provenance.RunRecord()  # the code loaded at the start: commit a
    run = record.finish()  # a commit landed while it ran
    assert run["commit"] == "a" * 40 and run["code_changed_during_run"] is True
