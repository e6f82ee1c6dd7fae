"""Scale-out (graspdiagram.scaleout): results in job order and the same for any worker count,
finished rows kept for a resume, a killed worker's job retried, Ray never needed without --ray.
The Ray tests share one local two-CPU Ray (module fixture); they skip where Ray is not installed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from graspdiagram.cli import main
from graspdiagram.data.render import RenderConfig
from graspdiagram.data.synthesize import synthesize_dataset
from graspdiagram.errors import GraspDiagramError
from graspdiagram.scaleout import LOCAL, InProcessPool, Job, ScaleOut, open_pool

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="WARNING")
    yield ray
    if started:
        ray.shutdown()


def _square(folder: str, i: int, fail_at: int = -1) -> dict:
    """A job that leaves one file per attempt; the first attempt of job `fail_at` is interrupted."""
    attempts = len(list(Path(folder).glob(f"{i}.*")))
    Path(folder, f"{i}.{attempts}").touch()
    if i == fail_at and attempts == 0:
        raise RuntimeError("interrupted")
    return {"i": i, "square": i * i}


def _die_once(folder: str, i: int) -> int:
    """Job 1 kills its own worker process on its first attempt."""
    attempts = len(list(Path(folder).glob(f"{i}.*")))
    Path(folder, f"{i}.{attempts}").touch()
    if i == 1 and attempts == 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return i * i


def _attempts(folder: Path) -> dict[int, int]:
    counts = {}
    for p in folder.iterdir():
        counts[int(p.name.split(".")[0])] = counts.get(int(p.name.split(".")[0]), 0) + 1
    return counts


def _jobs(n: int, fail_at: int = -1) -> list[Job]:
    return [Job(f"j{i:03d}", (i, fail_at)) for i in range(n)]


@pytest.mark.parametrize("backend", ["in-process", "ray"])
def test_an_interrupted_sweep_resumes_without_redoing_finished_rows(backend, tmp_path, request):
    if backend == "ray":
        request.getfixturevalue("ray_cluster")
    runs, partial = tmp_path / "runs", tmp_path / "report.partial"
    runs.mkdir()
    scaleout = ScaleOut(ray=None if backend == "in-process" else LOCAL, workers=None if backend == "in-process" else 1,
                        partial=partial, identity={"seed": 3})
    with pytest.raises(RuntimeError, match="interrupted"):
        with open_pool(scaleout) as pool:
            pool.map(_square, _jobs(5, fail_at=3), shared=str(runs), journal="rows", progress=False)
    kept = sorted(p.name for p in (partial / "rows").glob("j*.json"))
    assert kept == ["j000.json", "j001.json", "j002.json"]  # one worker: jobs 0-2 finished before 3 broke
    with open_pool(scaleout) as pool:
        rows = pool.map(_square, _jobs(5), shared=str(runs), journal="rows", progress=False)
    assert rows == [{"i": i, "square": i * i} for i in range(5)]
    assert _attempts(runs) == {0: 1, 1: 1, 2: 1, 3: 2, 4: 1}  # only the unfinished ran again
    assert not partial.exists()  # the report holds the rows now


def test_rows_of_a_run_with_other_options_are_refused(tmp_path):
    runs, partial = tmp_path / "runs", tmp_path / "report.partial"
    runs.mkdir()
    with pytest.raises(RuntimeError, match="interrupted"):
        with open_pool(ScaleOut(partial=partial, identity={"seed": 3})) as pool:
            pool.map(_square, _jobs(3, fail_at=2), shared=str(runs), journal="rows", progress=False)
    with pytest.raises(GraspDiagramError) as err:
        InProcessPool(ScaleOut(partial=partial, identity={"seed": 4})).map(
            _square, _jobs(3), shared=str(runs), journal="rows", progress=False)
    assert "--seed 3 -> 4" in err.value.problem and str(partial) in err.value.fix


def test_a_killed_worker_s_job_is_retried_and_no_row_is_lost_or_repeated(ray_cluster, tmp_path):
    with open_pool(ScaleOut(ray=LOCAL, workers=2)) as pool:
        rows = pool.map(_die_once, [Job(f"k{i}", (i,)) for i in range(4)], shared=str(tmp_path), progress=False)
    assert rows == [0, 1, 4, 9]
    assert _attempts(tmp_path) == {0: 1, 1: 2, 2: 1, 3: 1}


def _refuse(shared, i: int):
    raise GraspDiagramError(f"job {i} refused", "fix it")


def test_a_user_error_in_a_worker_reaches_the_command_as_itself(ray_cluster):
    with pytest.raises(GraspDiagramError) as err:
        with open_pool(ScaleOut(ray=LOCAL, workers=1)) as pool:
            pool.map(_refuse, [Job("bad", (4,))], progress=False)
    assert (err.value.problem, err.value.fix) == ("job 4 refused", "fix it")


def _synth(root: Path, scaleout: ScaleOut) -> dict[str, bytes]:
    with open_pool(scaleout) as pool:
        report = synthesize_dataset(root, classes=5, images=2, seed=5, progress=False, pool=pool,
                                    render_config=RenderConfig(image_size=48, models_per_scene=2))
    assert len(report.rendered) == 5
    files = {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}
    manifest = json.loads(files.pop("render_manifest.json"))
    for key in ("seconds", "models_root", "workers", "cluster"):
        manifest.pop(key)
    return {**files, "manifest": manifest}


def test_data_synth_writes_the_same_files_for_1_and_2_workers(ray_cluster, tmp_path):
    one = _synth(tmp_path / "one", ScaleOut(ray=LOCAL, workers=1))
    two = _synth(tmp_path / "two", ScaleOut(ray=LOCAL, workers=2))
    assert sum(name.endswith(".jpg") for name in one) == 10
    assert one == two


def _station(json_path: Path, *extra: str) -> dict:
    assert main(["bench", "station", "--arm", "panda", "--runs", "1", "--seconds", "0.1", "--grasp-trials", "3",
                 "--seed", "7", "--json", str(json_path), *extra]) == 0
    assert not json_path.with_suffix(".partial").exists()
    return json.loads(json_path.read_text())


def _without_timings(result: dict) -> dict:
    drop = {"run", "workers", "cluster"}  # the run record: command line, timings and load differ
    out = {k: v for k, v in result.items() if k not in drop}
    out["panda"] = {k: v for k, v in out["panda"].items() if not k.startswith("real_time_factor")}
    return out


def test_bench_station_gives_the_same_json_for_1_and_2_workers_and_in_process(ray_cluster, tmp_path):
    one = _station(tmp_path / "one.json", "--ray", "--workers", "1")
    two = _station(tmp_path / "two.json", "--ray", "--workers", "2")
    here = _station(tmp_path / "here.json")
    assert (one["workers"], two["workers"], here["workers"]) == (1, 2, 1)
    assert two["cluster"]["backend"] == "ray" and two["cluster"]["cpus"] == 2
    assert here["cluster"] == {"backend": "in-process"}
    assert [r["seed"] for r in two["panda"]["grasp_rows"]] == [7, 8, 9]
    assert _without_timings(one) == _without_timings(two) == _without_timings(here)


def test_ray_asked_for_without_ray_installed_names_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if not installed
    assert main(["bench", "station", "--arm", "panda", "--grasp-trials", "1", "--ray",
                 "--json", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert "needs Ray" in err and "pip install 'graspdiagram[ray]'" in err
    assert not (tmp_path / "r.json").exists()


def test_workers_without_ray_is_refused(tmp_path, capsys):
    assert main(["bench", "station", "--workers", "2", "--json", str(tmp_path / "r.json")]) == 2
    assert "--workers needs --ray" in capsys.readouterr().err


def test_without_ray_flag_ray_is_never_imported(tmp_path):
    code = ("import sys; from graspdiagram.cli import main; "
            f"rc = main(['bench', 'station', '--arm', 'panda', '--runs', '1', '--seconds', '0.1', "
            f"'--grasp-trials', '1', '--json', {str(tmp_path / 'r.json')!r}]); "
            "assert rc == 0; assert 'ray' not in sys.modules, 'ray was imported'")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads((tmp_path / "r.json").read_text())["panda"]["grasp_trials"] == 1
