"""One experiment run, and many in parallel through a pluggable `concurrent.futures` executor.

A run: open the port (``sim://`` in-process, or a real ``--port``), restore the robot's stored
parameters, apply the run's parameters, select the controller, start the recorder (the same CSV
as `fuzzydrive run`), ARM, START_TRAJECTORY with the scenario's start offset, log until the
trajectory is done (plus a tail), STOP_TRAJECTORY, and DISARM in a ``finally``. The log is then
scored by `metrics.log_metrics` — the same code that scores any robot log.

Parallel runs go through any `concurrent.futures.Executor`: ``executor_factory(jobs)`` is called
once per batch (default: a `ProcessPoolExecutor` of ``jobs`` processes; ``jobs = 1`` runs in
this process). A Dask cluster plugs in as::

    from distributed import Client
    client = Client("tcp://scheduler:8786")          # or Client() for a local cluster
    run_many(specs, executor_factory=lambda jobs: client.get_executor())

(`RunSpec` and `run_one` are plain picklable objects; each worker needs this package installed
and, for ``sim://``, the simulator.)
"""

from __future__ import annotations

import contextlib
import sys
import traceback
import urllib.parse
from collections.abc import Callable, Iterable
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from fuzzydrive.client import CommandRefused, Connection, LinkError, PortError, PortLost
from fuzzydrive.client.params import lookup
from fuzzydrive.experiment.metrics import DEFAULT_BAND_M, log_metrics
from fuzzydrive.experiment.scenarios import Scenario
from fuzzydrive.progress import progress_bar
from fuzzydrive.protocol import DEFAULT
from fuzzydrive.session import KEEPALIVE_S, Recorder, TrajectoryWatch, record, safe_disarm

#: The paper's three controllers (its Table 6), and every controller the experiments know:
#: those plus the baselines kanayama (speed-scheduled PID) and alg2 (the paper's Algorithm 2
#: without an outer loop, an ablation). Host names = ControllerMode names in messages.toml.
PAPER_CONTROLLERS = ("pid", "flc", "hybrid")
CONTROLLERS = (*PAPER_CONTROLLERS, "kanayama", "alg2")
DISTURBANCES = ("nominal", "slip", "odobias", "all")

ExecutorFactory = Callable[[int], Executor]


#: Simulation engines: ``sil`` the host-built core (``sim://``), ``avr`` the firmware ELF in
#: simavr around the same plant (``simavr://``, processor in the loop).
ENGINES = ("sil", "avr")
DEFAULT_ELF = "build/firmware/firmware.elf"


def sim_url(
    seed: int,
    disturbance: str,
    robot: str | None = None,
    engine: str = "sil",
    elf: str | None = None,
    *,
    pose_feedback: tuple[float, float, float] | None = None,
) -> str:
    """The in-process simulator's URL for one seed and disturbance preset (``speed=max``)."""
    q: dict[str, str] = {"seed": str(seed), "speed": "max", "disturbance": disturbance}
    if robot:
        q["robot"] = robot
    if pose_feedback is not None:
        q["pose"] = ",".join(f"{v:g}" for v in pose_feedback)
    if engine == "avr":
        return "simavr://?" + urllib.parse.urlencode({"elf": elf or DEFAULT_ELF, **q})
    return "sim://?" + urllib.parse.urlencode(q)


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs (picklable).

    Attributes
    ----------
    scenario : Scenario
        Path, speed, start offset.
    controller : str
        ``pid``, ``flc`` or ``hybrid``.
    seed : int
        Simulator seed (on a real robot: the repetition number).
    disturbance : str
        Simulator preset (``real`` on a robot).
    log_path : Path
        CSV log to write.
    params : tuple of (name, wire value)
        Parameters applied before the run (e.g. a tuned file's), in wire units.
    gains : str
        Label of the parameter set (``default``, ``tuned``...).
    port : str or None
        A real port/URL; None: the simulator (`sim_url`).
    robot : str or None
        Simulator robot file.
    inner : str
        Inner loop (``pi`` or ``motor_flc``).
    band_m : float
        Settling band [m].
    engine : str
        Simulator engine (`ENGINES`): ``sil`` or ``avr`` (the firmware ELF ``elf`` in simavr).
    elf : str or None
        Firmware ELF of the ``avr`` engine (default `DEFAULT_ELF`).
    pose_feedback : (rate_hz, noise_m, latency_s) or None
        Simulator: an overhead camera sending POSE_FIX frames (`fuzzydrive_sim.camera`); the
        robot fuses them with its ``pose_gain`` parameter (give it in ``params``).
    """

    scenario: Scenario
    controller: str
    seed: int
    disturbance: str
    log_path: Path
    params: tuple[tuple[str, int], ...] = ()
    gains: str = "default"
    port: str | None = None
    robot: str | None = None
    inner: str = "pi"
    band_m: float = DEFAULT_BAND_M
    engine: str = "sil"
    elf: str | None = None
    pose_feedback: tuple[float, float, float] | None = None

    @property
    def url(self) -> str:
        if self.port:
            return self.port
        return sim_url(
            self.seed,
            self.disturbance,
            self.robot,
            self.engine,
            self.elf,
            pose_feedback=self.pose_feedback,
        )

    def key(self) -> tuple[str, str, str, str]:
        """(gains, scenario, disturbance, controller): the cell this run belongs to."""
        return (self.gains, self.scenario.name, self.disturbance, self.controller)


@dataclass
class RunResult:
    """Outcome of one run: the log, the metrics, and what went wrong if anything."""

    spec: RunSpec
    outcome: str
    metrics: dict[str, float | None] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.outcome == "done" and self.error is None


def _restore_params(conn: Connection) -> None:
    """Start every run from the robot's stored parameters (defaults when none are stored)."""
    try:
        conn.command("PARAM_LOAD")
    except CommandRefused:
        conn.command("PARAM_RESET")


def _apply(conn: Connection, params: Iterable[tuple[str, int]]) -> None:
    for name, wire in params:
        conn.param_set(lookup(name).id, int(wire))


def run_one(spec: RunSpec, progress: TextIO | None = None) -> RunResult:
    """Run one trajectory and score its log (never raises for a failed run: see ``error``).

    Parameters
    ----------
    spec : RunSpec
        The run.
    progress : TextIO, optional
        Where to report the recorder's progress (None: quiet).
    """
    enums = DEFAULT.enums
    sc = spec.scenario
    conn = Connection(spec.url, log=progress)
    rec: Recorder | None = None
    outcome = "not started"
    error: str | None = None
    summary: dict[str, Any] = {}
    wheelbase_m = float(lookup("wheelbase").default) / 1e6
    try:
        fields = sc.start_fields()
        conn.open()
        _restore_params(conn)
        _apply(conn, spec.params)
        conn.command(
            "SET_MODE",
            controller=int(enums["ControllerMode"][spec.controller.upper()]),
            inner=int(enums["InnerLoopMode"][spec.inner.upper()]),
        )
        meta = {
            "run": f"trajectory={sc.name} controller={spec.controller} inner={spec.inner} "
            f"speed_m_s={sc.speed_m_s} radius_m={sc.radius_m} length_m={sc.length_m} "
            f"laps={sc.laps} direction=ccw duration_s=None",
            "experiment": f"scenario={sc.name} controller={spec.controller} seed={spec.seed} "
            f"disturbance={spec.disturbance} gains={spec.gains} offset_x_m={sc.offset_x_m} "
            f"offset_y_m={sc.offset_y_m} offset_heading_rad={sc.offset_heading_rad}",
            "params": " ".join(f"{k}={v}" for k, v in spec.params) or "none",
        }
        rec = Recorder(conn, spec.log_path, meta=meta, reconnect=False, progress=progress)
        rec.start()
        conn.command("ARM")
        conn.command("START_TRAJECTORY", **fields)
        limit = 3.0 * sc.duration_s + 10.0  # a run that never ends is a failure, not a hang
        watch = TrajectoryWatch(sc.tail_s)

        def stop(r: Recorder) -> bool:
            # a robot that restarted (watchdog, brown-out) boots idle and never reports done
            return watch(r) or r.restarts > 0

        problem = record(conn, rec, limit, 5.0, stop, keepalive_s=KEEPALIVE_S)
        outcome = watch.outcome
        if rec.restarts and outcome == "running":
            outcome = "restarted"
            problem = problem or (
                "the robot restarted during the run (watchdog or brown-out? see the log's "
                "'# gap' line); the run is void"
            )
        if outcome == "running":
            outcome = "time limit" if problem is None else "interrupted"
        if problem is not None:
            error = problem
        if conn.port is not None:
            with contextlib.suppress(LinkError):
                conn.command("STOP_TRAJECTORY")
            # the robot's own wheelbase turns the logged wheel speeds into its turn rate (asked
            # after the run, so the run's timing and bytes do not depend on it)
            with contextlib.suppress(LinkError):
                wheelbase_m = conn.param_get(lookup("wheelbase").id)["value"] / 1e6
    except (LinkError, PortError, PortLost, ValueError, OSError) as exc:
        error = f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # a bug must not kill a 700-run sweep; it is reported per run
        error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"
    finally:
        if conn.hello is not None:
            safe_disarm(conn, progress if progress is not None else _Null())
        if rec is not None and rec.writer is not None:
            summary = rec.finish()
        conn.close()
    result = RunResult(spec, outcome, summary=summary, error=error)
    if rec is not None and error is None:
        try:
            result.metrics = log_metrics(spec.log_path, spec.band_m, wheelbase_m)
        except ValueError as exc:
            result.error = f"scoring {spec.log_path}: {exc}"
    return result


class _Null:
    def write(self, s: str) -> int:
        return len(s)

    def flush(self) -> None:
        pass


def default_executor(jobs: int) -> Executor:
    """A `ProcessPoolExecutor` of ``jobs`` worker processes."""
    return ProcessPoolExecutor(max_workers=jobs)


def run_many(
    specs: list[RunSpec],
    jobs: int = 1,
    *,
    executor_factory: ExecutorFactory | None = None,
    progress: TextIO | None = None,
    before_each: Callable[[RunSpec], None] | None = None,
    executor: Executor | None = None,
) -> list[RunResult]:
    """Run every spec; results in the order of ``specs``.

    Parameters
    ----------
    specs : list of RunSpec
        The runs.
    jobs : int
        Parallel workers; 1 (or ``before_each`` given) runs them here, one at a time.
    executor_factory : callable, optional
        ``factory(jobs) -> concurrent.futures.Executor`` (default `default_executor`); e.g.
        ``lambda n: dask_client.get_executor()``.
    progress : TextIO, optional
        Where to show progress with an ETA (`fuzzydrive.progress`; None: quiet).
    before_each : callable, optional
        Called before each run when running sequentially (e.g. prompt the user to reposition a
        real robot).
    executor : Executor, optional
        An executor to use (and not shut down), e.g. one shared by the tuner's evaluations.
    """
    out: list[RunResult] = []
    bar = progress_bar(len(specs), "runs", progress)

    def report(i: int, r: RunResult) -> None:
        s = r.spec
        m = r.metrics.get("odo_avg_error_cm")
        what = f"avg {m:.2f} cm" if isinstance(m, float) else (r.error or r.outcome)
        bar.set_postfix_str(
            f"{s.scenario.name} {s.disturbance} {s.controller} seed {s.seed}: "
            f"{what.splitlines()[0]}",
            refresh=False,
        )
        bar.update(1)
        if i == len(specs):
            bar.close()

    if executor is None and (jobs <= 1 or before_each is not None or len(specs) <= 1):
        for i, s in enumerate(specs, 1):
            if before_each is not None:
                before_each(s)
            r = run_one(s)
            report(i, r)
            out.append(r)
        return out
    ex = executor if executor is not None else (executor_factory or default_executor)(jobs)
    try:
        futures = [ex.submit(run_one, s) for s in specs]
        for i, (s, f) in enumerate(zip(specs, futures, strict=True), 1):
            try:
                r = f.result()
            except Exception as exc:  # the worker died (BrokenProcessPool, a lost Dask worker)
                r = RunResult(s, "not run", error=f"worker failed: {type(exc).__name__}: {exc}")
            report(i, r)
            out.append(r)
    finally:
        if executor is None:
            ex.shutdown(wait=True)
    return out


def print_failures(results: list[RunResult], out: TextIO = sys.stderr) -> int:
    """Say which runs failed; return how many."""
    bad = [r for r in results if not r.ok]
    for r in bad[:10]:
        s = r.spec
        print(
            f"fuzzydrive: run failed: {s.scenario.name} {s.disturbance} {s.controller} seed "
            f"{s.seed} ({s.log_path}): {r.outcome} {r.error or ''}".rstrip(),
            file=out,
        )
    if len(bad) > 10:
        print(f"fuzzydrive: ... and {len(bad) - 10} more failed runs", file=out)
    return len(bad)
