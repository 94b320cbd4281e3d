"""Runs on a Dask distributed cluster: a worker killed mid-sweep loses no run; bad addresses."""

from __future__ import annotations

import logging
import math
import os
import signal
import socket
from pathlib import Path

import pytest

from fuzzydrive.experiment import runner
from fuzzydrive.experiment.cli import main
from fuzzydrive.experiment.runner import RunResult, RunSpec, run_many
from fuzzydrive.experiment.scenarios import Scenario

LINE = Scenario("line", speed_m_s=0.5, length_m=1.0, offset_y_m=-0.22, tail_s=0.1)


def _nan_is_none(m: dict[str, float | None]) -> dict[str, float | None]:
    return {k: None if v is None or math.isnan(v) else v for k, v in m.items()}


def _specs(log_dir: Path, seeds: int = 12) -> list[RunSpec]:
    return [
        RunSpec(LINE, c, s, "all", log_dir / f"{c}_{s}.csv")
        for s in range(1, seeds + 1)
        for c in ("pid", "flc", "hybrid")
    ]


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_loses_no_run_and_changes_no_result(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    reference = run_many(_specs(tmp_path / "ref"), jobs=1)
    assert all(r.ok for r in reference)
    specs = _specs(tmp_path / "dask")
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        ) as cluster,
        Client(cluster) as client,
    ):
        pids: dict[str, int] = client.run(os.getpid)
        assert len(pids) == 2
        killed: dict[str, object] = {}
        done: list[RunResult] = []

        def kill_one_once_some_are_in(r: RunResult) -> None:
            done.append(r)
            if killed or len(done) < 4:
                return
            busy = {w: keys for w, keys in client.processing().items() if keys and w in pids}
            if busy:  # a worker with a run in hand, so that run must be retried elsewhere
                w = sorted(busy)[0]
                os.kill(pids[w], signal.SIGKILL)
                killed.update(worker=w, pid=pids[w], runs_left=len(specs) - len(done))

        res = run_many(
            specs, executor=client.get_executor(pure=False), on_result=kill_one_once_some_are_in
        )
        assert killed, "no worker was busy once results came in: nothing was killed"
        assert killed["runs_left"] > 0
        assert killed["pid"] not in client.run(os.getpid).values()  # that process is gone
    assert len(res) == len(specs) and all(r.ok for r in res), [r.error for r in res if not r.ok]
    assert [r.spec for r in res] == specs
    for r, ref in zip(res, reference, strict=True):
        assert r.outcome == ref.outcome
        assert _nan_is_none(r.metrics) == _nan_is_none(ref.metrics), r.spec  # deterministic


@pytest.mark.slow
def test_experiment_on_local_dask_workers_equals_jobs_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    argv = ["experiment", "--scenario", "line", "--speed", "0.5", "--seeds", "2", "--quiet"]
    argv += ["--controllers", "pid,hybrid", "--disturbance", "nominal", "--json"]
    assert main([*argv, "--logs", str(tmp_path / "a"), "--dask", "local:2"]) == 0
    on_dask = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert main([*argv, "--logs", str(tmp_path / "b"), "--jobs", "1"]) == 0
    here = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert on_dask["runs"] == 4 and on_dask["failed_runs"] == 0
    assert on_dask["cells"] == here["cells"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
    return port


@pytest.mark.parametrize("command", ["experiment", "tune"])
@pytest.mark.parametrize(
    ("address", "message"),
    [
        ("foo", "argument --dask: not a scheduler address; tcp://HOST:PORT"),
        ("tcp://host", "argument --dask: not a scheduler address"),
        ("local:0", "argument --dask: local:N needs N >= 1"),
        ("tcp://host:99999", "argument --dask: not a scheduler address"),
    ],
)
def test_a_bad_dask_address_is_refused_by_the_parser(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, address: str, message: str
) -> None:
    argv = [command, "--dask", address]
    argv += ["-o", str(tmp_path)] if command == "tune" else ["--logs", str(tmp_path / "l")]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "l").exists() and not list(tmp_path.glob("tuned_*"))


@pytest.mark.parametrize("command", ["experiment", "tune"])
def test_an_unreachable_scheduler_is_one_line_and_exit_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    command: str,
) -> None:
    monkeypatch.setattr(runner, "DASK_CONNECT_TIMEOUT_S", 0.5)
    address = f"tcp://127.0.0.1:{_free_port()}"
    argv = [command, "--dask", address, "--scenario", "line", "--quiet"]
    argv += ["-o", str(tmp_path)] if command == "tune" else ["--logs", str(tmp_path / "l")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"fuzzydrive: error: --dask {address}: cannot reach the Dask scheduler")
    assert err.count("\n") == 1, err
    assert not list(tmp_path.glob("tuned_*"))


@pytest.mark.slow
def test_tuning_on_local_dask_workers_equals_tuning_here(tmp_path: Path) -> None:
    """Differential evolution's generations as Dask batches: the same points, the same result."""
    from fuzzydrive.experiment.runner import dask_cluster
    from fuzzydrive.experiment.tune import tune_all

    sc = [Scenario("line", speed_m_s=0.5, length_m=0.8, offset_y_m=-0.22, tail_s=0.1)]
    here = tune_all(["pid"], sc, [1000], 15, tmp_path / "a", population=5, warnings=None)
    with dask_cluster("local:2") as factory:
        there = tune_all(
            ["pid"], sc, [1000], 15, tmp_path / "b", executor_factory=factory, population=5
        )
    assert here[0].evaluations > 5  # at least one generation after the first population
    assert [r.as_dict()["after"] for r in there] == [r.as_dict()["after"] for r in here]
    assert there[0].cost_after == here[0].cost_after
