"""One experiment run, and many in parallel through a pluggable `concurrent.futures` executor.

A run: open the port (``sim://`` in-process, or a real ``--port``), restore the robot's stored
parameters, apply the run's parameters, select the controller, start the recorder (the same CSV
as `fuzzydrive run`), ARM, START_TRAJECTORY with the scenario's start offset, log until the
trajectory is done (plus a tail), STOP_TRAJECTORY, and DISARM in a ``finally``. The log is then
scored by `metrics.log_metrics` — the same code that scores any robot log.

Parallel runs go through any `concurrent.futures.Executor`: ``executor_factory(jobs)`` is called
once per batch (default: a `ProcessPoolExecutor` of ``jobs`` processes; ``jobs = 1`` and no
factory runs in this process). A Dask distributed cluster plugs in through `dask_cluster`
(``fuzzydrive experiment --dask ADDRESS``)::

    with dask_cluster("tcp://scheduler:8786") as factory:     # or "local:4"
        run_many(specs, executor_factory=factory)

(`RunSpec` and `run_one` are plain picklable objects; each worker needs this package installed
and, for ``sim://``, the simulator. A run on a worker that dies is given to another worker by the
scheduler.)
"""

from __future__ import annotations

import contextlib
import logging
import re
import sys
import traceback
import urllib.parse
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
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


def sim_url(  # noqa: PLR0917  (positional since it was written; overrides added last)
    seed: int,
    disturbance: str,
    robot: str | None = None,
    engine: str = "sil",
    elf: str | None = None,
    overrides: tuple[str, ...] = (),
    *,
    pose_feedback: tuple[float, float, float] | None = None,
) -> str:
    """The in-process simulator's URL for one seed and disturbance preset (``speed=max``);
    ``overrides`` (``section.key=value``) change the robot after the preset."""
    q: dict[str, str] = {"seed": str(seed), "speed": "max", "disturbance": disturbance}
    if robot:
        q["robot"] = robot
    if pose_feedback is not None:
        q["pose"] = ",".join(f"{v:g}" for v in pose_feedback)
    sets = [("set", o) for o in overrides]
    if engine == "avr":
        return "simavr://?" + urllib.parse.urlencode(
            [*{"elf": elf or DEFAULT_ELF, **q}.items(), *sets]
        )
    return "sim://?" + urllib.parse.urlencode([*q.items(), *sets])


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
    overrides : tuple of str
        Robot variation: simulator overrides ``section.key=value`` applied after the preset
        (`scenarios.robot_variation`; ignored on a real robot).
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
    overrides: tuple[str, ...] = ()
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
            self.overrides,
            pose_feedback=self.pose_feedback,
        )

    def key(self) -> tuple[str, str, str, str]:
        """(gains, scenario key, disturbance, controller): the cell this run belongs to."""
        return (self.gains, self.scenario.key, self.disturbance, self.controller)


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
            f"offset_y_m={sc.offset_y_m} offset_heading_rad={sc.offset_heading_rad}"
            + (f" label={sc.label}" if sc.label else "")
            + (f" robot_overrides={','.join(spec.overrides)}" if spec.overrides else ""),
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


class ClusterError(RuntimeError):
    """A Dask address that is not valid or a scheduler that cannot be reached (one line)."""


#: How long `dask_cluster` tries to reach a scheduler [s].
DASK_CONNECT_TIMEOUT_S = 10.0
_LOCAL_RE = re.compile(r"local:(\d+)")
_REMOTE_RE = re.compile(r"(tcp|tls)://[^\s:/]+:\d{1,5}")
DASK_ADDRESS_HELP = "tcp://HOST:PORT (a running scheduler) or local:N (N local worker processes)"


def check_dask_address(address: str) -> str:
    """``address`` if it is ``tcp://host:port``, ``tls://host:port`` or ``local:N``."""
    m = _LOCAL_RE.fullmatch(address)
    if m is not None:
        if int(m.group(1)) < 1:
            raise ClusterError(f"--dask {address}: local:N needs N >= 1 worker processes")
        return address
    if _REMOTE_RE.fullmatch(address) is None or not 0 < int(address.rsplit(":", 1)[1]) < 65536:
        raise ClusterError(f"--dask {address}: not a scheduler address; {DASK_ADDRESS_HELP}")
    return address


@contextlib.contextmanager
def dask_cluster(
    address: str, timeout_s: float | None = None
) -> Iterator[Callable[[int], Executor]]:
    """An executor factory whose executors submit to a Dask distributed scheduler.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (or ``tls://``) of a running scheduler, or ``local:N``: start a
        `distributed.LocalCluster` of N single-threaded worker processes here (closed on exit).
    timeout_s : float, optional
        How long to try to reach the scheduler (default `DASK_CONNECT_TIMEOUT_S`).

    Raises
    ------
    ClusterError
        A bad address, no ``distributed`` installed, or a scheduler that cannot be reached.
    """
    check_dask_address(address)
    try:
        # only with --dask: distributed takes ~1 s to import and is an optional extra
        import distributed  # noqa: PLC0415
    except ImportError:
        raise ClusterError(
            "--dask needs dask and distributed: pip install 'fuzzydrive[dask]'"
        ) from None
    timeout = DASK_CONNECT_TIMEOUT_S if timeout_s is None else timeout_s
    cluster: Any = None
    try:
        m = _LOCAL_RE.fullmatch(address)
        if m is not None:
            cluster = distributed.LocalCluster(
                n_workers=int(m.group(1)),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            client = distributed.Client(cluster, timeout=timeout)
        else:
            client = distributed.Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ClusterError(f"--dask {address}: cannot reach the Dask scheduler ({why})") from None
    try:
        # pure=False: two identical specs are two runs (the simulator is deterministic anyway)
        yield lambda _jobs: client.get_executor(pure=False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_many(
    specs: list[RunSpec],
    jobs: int = 1,
    *,
    executor_factory: ExecutorFactory | None = None,
    progress: TextIO | None = None,
    before_each: Callable[[RunSpec], None] | None = None,
    executor: Executor | None = None,
    on_result: Callable[[RunResult], None] | None = None,
) -> list[RunResult]:
    """Run every spec; results in the order of ``specs``.

    Parameters
    ----------
    specs : list of RunSpec
        The runs.
    jobs : int
        Parallel workers; 1 without an executor (or ``before_each`` given) runs them here, one
        at a time.
    executor_factory : callable, optional
        ``factory(jobs) -> concurrent.futures.Executor`` (default `default_executor`; given, it
        is used whatever ``jobs``), e.g. from `dask_cluster`.
    progress : TextIO, optional
        Where to show progress with an ETA (`fuzzydrive.progress`; None: quiet).
    before_each : callable, optional
        Called before each run when running sequentially (e.g. prompt the user to reposition a
        real robot).
    executor : Executor, optional
        An executor to use (and not shut down), e.g. one shared by the tuner's evaluations.
    on_result : callable, optional
        Called with each result as it arrives (in the order the runs finish).
    """
    out: list[RunResult | None] = [None] * len(specs)
    bar = progress_bar(len(specs), "runs", progress)

    def report(r: RunResult) -> None:
        s = r.spec
        m = r.metrics.get("odo_avg_error_cm")
        what = f"avg {m:.2f} cm" if isinstance(m, float) else (r.error or r.outcome)
        bar.set_postfix_str(
            f"{s.scenario.name} {s.disturbance} {s.controller} seed {s.seed}: "
            f"{what.splitlines()[0]}",
            refresh=False,
        )
        bar.update(1)
        if on_result is not None:
            on_result(r)

    pooled = executor is not None or executor_factory is not None
    if before_each is not None or not (pooled or (jobs > 1 and len(specs) > 1)):
        for i, s in enumerate(specs):
            if before_each is not None:
                before_each(s)
            out[i] = r = run_one(s)
            report(r)
        bar.close()
        return [r for r in out if r is not None]
    ex = executor if executor is not None else (executor_factory or default_executor)(jobs)
    try:
        futures: dict[Future[RunResult], int] = {
            ex.submit(run_one, s): i for i, s in enumerate(specs)
        }
        for f in as_completed(futures):
            i = futures[f]
            try:
                r = f.result()
            except Exception as exc:  # the worker died (BrokenProcessPool, a run Dask gave up on)
                r = RunResult(
                    specs[i], "not run", error=f"worker failed: {type(exc).__name__}: {exc}"
                )
            out[i] = r
            report(r)
    finally:
        bar.close()
        if executor is None:
            ex.shutdown(wait=True)
    return [r for r in out if r is not None]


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
