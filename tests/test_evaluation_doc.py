"""docs/evaluation.md lists every bench's sets with the roles the code gives them (SETS in
graspdiagram/bench/*.py), and names no set the code lacks."""

import importlib
import pkgutil
import re

import graspdiagram.bench
from graspdiagram.paths import REPO_DIR

NOT_BENCHES = {"common", "sets", "provenance"}  # bench plumbing, no bench of its own
BENCH = re.compile(r"`bench ([\w-]+)`")


def doc_sets() -> set[tuple[str, str, str]]:
    """(bench, set, role) of every row of the table under '## The sets'."""
    text = (REPO_DIR / "docs" / "evaluation.md").read_text()
    table = text.split("## The sets", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in table.splitlines() if line.startswith("|")][2:]  # header, rule
    found: dict[str, dict[str, str]] = {}
    benches: list[str] = []
    pending = []  # rows that copy another bench's sets ("as `bench cpcvv`")
    for row in rows:
        bench_cell, set_cell, role_cell = (c.strip() for c in row.strip("|").split("|")[:3])
        if bench_cell != "the same":
            benches = BENCH.findall(bench_cell)
        assert benches, f"no `bench NAME` in the row {row!r}"
        copied = BENCH.findall(set_cell) if set_cell.startswith("as ") else []
        if copied:
            pending.append((benches, copied[0]))
            continue
        name = re.fullmatch(r"`([\w-]+)`", set_cell)
        assert name, f"the set cell {set_cell!r} is neither `NAME` nor as `bench OTHER`"
        assert role_cell in ("development", "evaluation"), row
        for bench in benches:
            found.setdefault(bench, {})[name.group(1)] = role_cell
    for benches, source in pending:
        for bench in benches:
            found.setdefault(bench, {}).update(found[source])
    return {(bench, name, role) for bench, sets in found.items() for name, role in sets.items()}


def code_sets() -> tuple[set[tuple[str, str, str]], set[str]]:
    """(bench, set, role) of every non-external set in the bench modules' SETS, and the
    modules without SETS."""
    sets, missing = set(), set()
    for info in pkgutil.iter_modules(graspdiagram.bench.__path__):
        if info.name in NOT_BENCHES:
            continue
        module = importlib.import_module(f"graspdiagram.bench.{info.name}")
        if not hasattr(module, "SETS"):
            missing.add(info.name)
            continue
        sets |= {(s.bench, s.name, s.role) for s in module.SETS if s.role != "external"}
    return sets, missing


def test_the_doc_table_reads_as_expected():
    doc = doc_sets()
    assert ("colour", "synth-test", "evaluation") in doc  # copied from `bench cpcvv`
    assert ("station", "eval", "evaluation") in doc and ("single-demo-training", "dev", "development") in doc


def test_every_set_in_the_code_is_in_the_doc_with_its_role_and_back():
    doc = doc_sets()
    code, missing = code_sets()
    # bench voice gets its SETS from its own slice of work; until then its rows are not compared
    assert missing <= {"voice"}, f"bench modules without SETS: {sorted(missing)}"
    if "voice" in missing:
        doc = {row for row in doc if row[0] != "voice"}
    assert code - doc == set(), "sets in the code that docs/evaluation.md lacks (or gives another role)"
    assert doc - code == set(), "sets in docs/evaluation.md that no bench's SETS holds"
