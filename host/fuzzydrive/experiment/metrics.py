"""Tracking metrics from a telemetry log — the same code scores robot, simulator and simavr logs.

Definitions (docs/experiments.md). The run window is the rows whose ``traj_state`` is
``running`` (the reference is moving); time ``t`` [s] is `robot_time_s` from the first of them.
With p(t) the robot's position and r(t) the time-indexed reference (``ref_x_mm``, ``ref_y_mm``):

* position error ``e(t) = |p(t) - r(t)|``; average, maximum and RMS over the window;
* settling time: the first ``t_s`` with ``e(t) <= band`` for every ``t >= t_s`` (NaN when the
  last sample is outside the band, 0 when every sample is inside);
* steady-state error: the mean of ``e`` over the last 25 % of the window (by time);
* angular deviation: ``|wrap(theta_r - theta)|`` in degrees, mean and maximum;
* distance to path: the geometric distance from p(t) to the reference *path* (the polyline of
  every reference point of the window), mean / max / RMS — insensitive to being early or late.

Transient and steady state are split at the settling time ``t_s`` of the odometry (the
controller's own view; the truth's metrics use the same split, since the truth drifts away with
the odometry's error and may never settle although the controller has):

* transient: ``iae_transient_cm_s``, the integral of ``e`` over ``[0, t_s]`` (over the whole
  window when the run never settles); ``overshoot_path_cm``, the largest lateral error on the
  far side of the reference after the first crossing (lateral: in the reference's frame);
  the settling time itself;
* steady state (``t >= t_s``; NaN when the run never settles): ``steady_xte_mean_cm`` and
  ``steady_xte_rms_cm``, mean and RMS of the cross-track error (the distance to the path).

The paper's composite figure is the average error, which mixes both phases.

Each is computed for p = odometry (``x_mm``, what the controller sees) and, when the log has
ground truth (simulator), for p = the true pose (``gt_x_um``, what a pen would draw). The
reference and the odometry share the frame of the robot's boot pose; so does the simulator's
ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from fuzzydrive.protocol import DEFAULT
from fuzzydrive.session.logfile import Columns, LogMeta, read_log, robot_time_s

FloatArray = npt.NDArray[np.float64]

#: Default settling band [m] (5 cm unless told).
DEFAULT_BAND_M = 0.05
#: Fraction of the window at its end used for the steady-state error.
STEADY_FRACTION = 0.25

_RUNNING = int(DEFAULT.enums["TrajectoryState"]["RUNNING"])


def wrap_angle(a: FloatArray) -> FloatArray:
    """Wrap angles [rad] to (-pi, pi]."""
    out: FloatArray = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return out


#: A hole in the samples longer than this [s] is an outage, not dropped frames: it is not
#: counted as observed time (see `time_weights`).
MAX_HOLE_S = 0.5


def time_weights(t: FloatArray) -> FloatArray:
    """Weights that make a weighted mean a mean over *time*, robust to dropped frames.

    Each sample stands for half the interval to each neighbour (the ends for half a nominal
    period — the median interval — beyond them), so with the regular 50 Hz telemetry every
    sample weighs the same and the weighted mean is the plain mean; a lost frame's interval
    goes to its neighbours instead of vanishing, so a region with lost frames keeps its
    share of the time. An interval longer than `MAX_HOLE_S` (an outage) counts as one nominal
    period: time not observed is not filled with the samples next to it.
    """
    n = len(t)
    if n < 2:
        return np.ones(n)
    raw = np.diff(t)
    pos = raw[raw > 0]
    nominal = float(np.median(pos)) if len(pos) else 1.0
    dt = np.where(raw <= MAX_HOLE_S, raw, nominal)
    dt = np.where(raw > 0, dt, 0.0)  # rows of one instant share it
    w: FloatArray = np.empty(n)
    w[0] = 0.5 * (nominal + dt[0])
    w[-1] = 0.5 * (dt[-1] + nominal)
    w[1:-1] = 0.5 * (dt[:-1] + dt[1:])
    return w


def _mean(v: FloatArray, w: FloatArray) -> float:
    return float(np.sum(v * w) / np.sum(w))


def settling_time(t: FloatArray, err: FloatArray, band: float) -> float:
    """First time after which ``err`` stays inside ``band``.

    Parameters
    ----------
    t : ndarray
        Sample times [s], increasing, ``t[0]`` the start of the window.
    err : ndarray
        Error magnitude [m] at each sample.
    band : float
        Band [m]; a sample is inside when ``err <= band``.

    Returns
    -------
    float
        ``t[k] - t[0]`` [s] for the smallest k such that every sample from k on is inside;
        0.0 when all are inside; NaN when the last sample is outside (never settled) or there is
        no sample.
    """
    if len(err) == 0:
        return math.nan
    outside = np.flatnonzero(~(err <= band))  # NaN counts as outside
    if len(outside) == 0:
        return 0.0
    k = int(outside[-1]) + 1
    if k >= len(err):
        return math.nan
    return float(t[k] - t[0])


def steady_state(t: FloatArray, err: FloatArray, fraction: float = STEADY_FRACTION) -> float:
    """Mean of ``err`` over the last ``fraction`` of the window's duration (NaN if empty);
    a mean over time (`time_weights`)."""
    if len(err) == 0:
        return math.nan
    t_from = t[-1] - fraction * (t[-1] - t[0])
    sel = t >= t_from
    return _mean(err[sel], time_weights(t[sel]))


def _seg_dist(p: FloatArray, a: FloatArray, d: FloatArray, dd: FloatArray) -> FloatArray:
    """Distance from points p (n, 2) to segments a + u d (n, k, 2), u in [0, 1]."""
    u = np.einsum("nmk,nmk->nm", p[:, None, :] - a, d) / dd
    u = np.clip(u, 0.0, 1.0)
    q = a + u[..., None] * d
    out: FloatArray = np.sqrt(np.min(np.sum((p[:, None, :] - q) ** 2, axis=2), axis=1))
    return out


#: Above this many point-segment pairs, only the segments next to the nearest vertices are tried.
BRUTE_FORCE_PAIRS = 200_000
NEAREST_VERTICES = 8


def distance_to_polyline(px: FloatArray, py: FloatArray, path: FloatArray) -> FloatArray:
    """Euclidean distance from each point to a polyline.

    Exact (every segment) for small inputs; above `BRUTE_FORCE_PAIRS` point-segment pairs the
    segments adjacent to the `NEAREST_VERTICES` nearest vertices (k-d tree) are tried, which is
    exact for the densely sampled reference paths of a log (vertices 4 mm apart at 0.2 m/s).

    Parameters
    ----------
    px, py : ndarray
        Points [m].
    path : ndarray, shape (M, 2)
        Polyline vertices [m] (M >= 1).

    Returns
    -------
    ndarray
        Distance [m] from each point to the nearest segment (or vertex).
    """
    pts = np.column_stack([px, py]).astype(np.float64)
    if len(path) == 1:
        out1: FloatArray = np.hypot(px - path[0, 0], py - path[0, 1])
        return out1
    a = path[:-1]
    d = path[1:] - a
    dd = np.einsum("ij,ij->i", d, d)
    dd = np.where(dd > 0, dd, 1.0)
    m = len(a)
    if len(pts) * m <= BRUTE_FORCE_PAIRS:
        return _seg_dist(pts, np.broadcast_to(a, (len(pts), m, 2)), d[None], dd[None])
    # scipy here only when used (its submodules add ~0.3 s to every command's start-up)
    from scipy.spatial import cKDTree  # noqa: PLC0415

    k = min(NEAREST_VERTICES, len(path))
    _, idx = cKDTree(path).query(pts, k=k)
    idx = np.asarray(idx).reshape(len(pts), k)
    seg = np.concatenate([np.clip(idx - 1, 0, m - 1), np.clip(idx, 0, m - 1)], axis=1)
    return _seg_dist(pts, a[seg], d[seg], dd[seg])


def _dedupe(path: FloatArray) -> FloatArray:
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.any(np.diff(path, axis=0) != 0, axis=1)
    out: FloatArray = path[keep]
    return out


@dataclass(frozen=True)
class Window:
    """The running part of a log, in SI units (all arrays the same length)."""

    t: FloatArray  #: time since the start of the trajectory [s]
    ref_x: FloatArray  #: reference [m]
    ref_y: FloatArray
    ref_th: FloatArray  #: reference heading [rad]
    x: FloatArray  #: odometry [m]
    y: FloatArray
    th: FloatArray  #: odometry heading [rad]
    gt_x: FloatArray | None  #: ground truth [m] (None: no ground truth in the log)
    gt_y: FloatArray | None
    gt_th: FloatArray | None
    exec_us: FloatArray  #: tick execution time [µs] as the firmware reports it
    exec_max_us: FloatArray
    omega_cmd: FloatArray  #: commanded turn rate (v_cmd_r - v_cmd_l) / b [rad/s]
    e_y: FloatArray  #: cross-track error as the firmware reports it [m]


def _truth_in_odometry_frame(  # noqa: PLR0917  (the arrays are positional by nature)
    gx: FloatArray, gy: FloatArray, gth: FloatArray, x: FloatArray, y: FloatArray, th: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The true path moved rigidly so that it starts where the odometry starts the run.

    The simulator's truth and the odometry share the frame of the robot's boot pose, but only
    until the odometry has drifted: after earlier runs (a calibration, say) on the same robot
    the two frames differ by the drift so far, and comparing the truth with the reference would
    measure that, not the run. Aligned at the run's first row, the truth is what a pen on the
    floor draws from where this run started (the identity for a robot's first run).
    """
    d = float(th[0] - gth[0])
    c, s = math.cos(d), math.sin(d)
    dx, dy = gx - gx[0], gy - gy[0]
    return x[0] + c * dx - s * dy, y[0] + s * dx + c * dy, wrap_angle(gth + d)


def window(cols: Columns, meta: LogMeta, wheelbase_m: float = 0.25) -> Window:
    """Select the rows where the trajectory runs and convert them to SI units.

    Parameters
    ----------
    cols, meta
        From `read_log`.
    wheelbase_m : float
        Wheelbase [m] for the commanded turn rate (the paper's robot: 0.25 m).

    Raises
    ------
    ValueError
        No row with ``traj_state`` = running.
    """
    sel = cols["traj_state"] == _RUNNING
    if not np.any(sel):
        raise ValueError("the log has no row with traj_state = running")
    t_all = robot_time_s(cols)
    t = t_all[sel] - t_all[sel][0]

    def c(name: str, scale: float) -> FloatArray:
        out: FloatArray = cols[name][sel] * scale
        return out

    gt = meta.has_ground_truth and bool(np.isfinite(cols["gt_x_um"][sel]).any())
    gt_x = gt_y = gt_th = None
    if gt:
        gt_x, gt_y, gt_th = _truth_in_odometry_frame(
            c("gt_x_um", 1e-6), c("gt_y_um", 1e-6), c("gt_theta_urad", 1e-6),
            c("x_mm", 1e-3), c("y_mm", 1e-3), c("theta_mrad", 1e-3),
        )  # fmt: skip
    return Window(
        t=t,
        ref_x=c("ref_x_mm", 1e-3),
        ref_y=c("ref_y_mm", 1e-3),
        ref_th=c("ref_theta_mrad", 1e-3),
        x=c("x_mm", 1e-3),
        y=c("y_mm", 1e-3),
        th=c("theta_mrad", 1e-3),
        gt_x=gt_x,
        gt_y=gt_y,
        gt_th=gt_th,
        exec_us=c("exec_us", 1.0),
        exec_max_us=c("exec_max_us", 1.0),
        omega_cmd=(c("v_cmd_r_mm_s", 1e-3) - c("v_cmd_l_mm_s", 1e-3)) / wheelbase_m,
        e_y=c("e_y_mm", 1e-3),
    )


def pose_metrics(  # noqa: PLR0917  (the arrays are positional by nature)
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    th: FloatArray,
    ref_x: FloatArray,
    ref_y: FloatArray,
    ref_th: FloatArray,
    band_m: float = DEFAULT_BAND_M,
    split_s: float | None = None,
) -> dict[str, float]:
    """The metrics of one trajectory (p, theta) against a reference (r, theta_r).

    Parameters
    ----------
    t : ndarray
        Time from the start [s].
    x, y, th : ndarray
        Robot position [m] and heading [rad].
    ref_x, ref_y, ref_th : ndarray
        Time-indexed reference [m], [rad]; its points also define the path.
    band_m : float
        Settling band [m].
    split_s : float, optional
        Where the transient ends and the steady state begins [s] (NaN: never); default this
        trajectory's own settling time. `window_metrics` passes the odometry's to the truth.

    Returns
    -------
    dict
        ``avg_error_cm``, ``max_error_cm``, ``rms_error_cm``, ``settling_time_s``,
        ``steady_state_error_cm``, ``angular_dev_deg`` (mean |heading error|),
        ``angular_dev_max_deg``, ``angular_dev_rms_deg``, ``path_dist_avg_cm``,
        ``path_dist_max_cm``, ``path_dist_rms_cm``, ``final_error_cm``; transient
        ``iae_transient_cm_s``, ``overshoot_path_cm``; steady state ``steady_xte_mean_cm``,
        ``steady_xte_rms_cm`` (NaN when never settled).
    """
    # a sample whose position or reference is missing (an empty cell is NaN) is dropped; the
    # heading metrics use the samples whose two headings are there
    ok = np.isfinite(t) & np.isfinite(x) & np.isfinite(y) & np.isfinite(ref_x) & np.isfinite(ref_y)
    t, x, y, th = t[ok], x[ok], y[ok], th[ok]
    ref_x, ref_y, ref_th = ref_x[ok], ref_y[ok], ref_th[ok]
    if len(t) == 0:
        return {k: math.nan for k in METRIC_NAMES}
    w = time_weights(t)  # means are over time, whatever frames were lost
    e = np.hypot(x - ref_x, y - ref_y)
    eth = np.abs(wrap_angle(ref_th - th))
    hok = np.isfinite(eth)
    eth, wth = (eth[hok], time_weights(t[hok])) if hok.any() else (np.array([math.nan]), w[:1])
    path = _dedupe(np.column_stack([ref_x, ref_y]))
    dp = distance_to_polyline(x, y, path)
    ts_own = settling_time(t, e, band_m)
    ts = ts_own if split_s is None else split_s
    trans = t <= ts if math.isfinite(ts) else np.ones(len(t), dtype=bool)
    steady = t >= ts if math.isfinite(ts) else np.zeros(len(t), dtype=bool)
    # lateral error in the reference's frame (+ left of it): its overshoot
    lat = -(x - ref_x) * np.sin(ref_th) + (y - ref_y) * np.cos(ref_th)
    ws = time_weights(t[steady]) if steady.any() else w[:0]
    return {
        "avg_error_cm": 100.0 * _mean(e, w),
        "max_error_cm": 100.0 * float(np.max(e)),
        "rms_error_cm": 100.0 * math.sqrt(_mean(e**2, w)),
        "settling_time_s": ts_own,
        "steady_state_error_cm": 100.0 * steady_state(t, e),
        "final_error_cm": 100.0 * float(e[-1]),
        "angular_dev_deg": math.degrees(_mean(eth, wth)),
        "angular_dev_max_deg": math.degrees(float(np.max(eth))),
        "angular_dev_rms_deg": math.degrees(math.sqrt(_mean(eth**2, wth))),
        "path_dist_avg_cm": 100.0 * _mean(dp, w),
        "path_dist_max_cm": 100.0 * float(np.max(dp)),
        "path_dist_rms_cm": 100.0 * math.sqrt(_mean(dp**2, w)),
        "iae_transient_cm_s": 100.0 * float(np.sum((e * w)[trans])),
        "overshoot_path_cm": 100.0 * overshoot_m(lat),
        "steady_xte_mean_cm": 100.0 * _mean(dp[steady], ws) if steady.any() else math.nan,
        "steady_xte_rms_cm": (
            100.0 * math.sqrt(_mean(dp[steady] ** 2, ws)) if steady.any() else math.nan
        ),
    }


METRIC_NAMES = (
    "avg_error_cm",
    "max_error_cm",
    "rms_error_cm",
    "settling_time_s",
    "steady_state_error_cm",
    "final_error_cm",
    "angular_dev_deg",
    "angular_dev_max_deg",
    "angular_dev_rms_deg",
    "path_dist_avg_cm",
    "path_dist_max_cm",
    "path_dist_rms_cm",
    "iae_transient_cm_s",
    "overshoot_path_cm",
    "steady_xte_mean_cm",
    "steady_xte_rms_cm",
)
#: Which phase each metric describes: ``transient``, ``steady`` (after settling) or ``composite``
#: (both: the paper's figures over the whole window).
METRIC_PHASE: dict[str, str] = {
    "iae_transient_cm_s": "transient",
    "overshoot_path_cm": "transient",
    "settling_time_s": "transient",
    "max_error_cm": "transient",
    "steady_xte_mean_cm": "steady",
    "steady_xte_rms_cm": "steady",
    "steady_state_error_cm": "steady",
    "final_error_cm": "steady",
}


def overshoot_m(e_y: FloatArray) -> float:
    """Cross-track overshoot [m]: the largest error on the far side after the first crossing.

    ``e_y`` starts on one side (the start offset); after it first changes sign, the largest
    magnitude of opposite sign is the overshoot (0 when it never crosses).
    """
    e_y = e_y[np.isfinite(e_y)]  # a missing sample is not a crossing
    if len(e_y) == 0:
        return 0.0
    s0 = np.sign(e_y[np.flatnonzero(e_y != 0)[0]]) if np.any(e_y != 0) else 0.0
    if s0 == 0:
        return 0.0
    far = -s0 * e_y
    cross = np.flatnonzero(far > 0)
    if len(cross) == 0:
        return 0.0
    return float(np.max(far[cross[0] :]))


def window_metrics(w: Window, band_m: float = DEFAULT_BAND_M) -> dict[str, float | None]:
    """Every metric of a run window: ``odo_*`` (odometry), ``gt_*`` (truth, None without it),
    the controller's effort and the firmware's own execution time.

    Returns
    -------
    dict
        ``odo_<metric>`` and ``gt_<metric>`` for each of `METRIC_NAMES`; ``duration_s``;
        ``overshoot_cm`` (odometry cross-track); ``omega_rate_rms`` [rad/s²] (RMS of the
        commanded turn-rate change per second, a smoothness figure); ``exec_us_mean``,
        ``exec_us_max`` [µs] — None when every sample is 0 (the host build in the simulator
        reports no execution time).
    """
    out: dict[str, float | None] = {}
    for k, v in pose_metrics(w.t, w.x, w.y, w.th, w.ref_x, w.ref_y, w.ref_th, band_m).items():
        out["odo_" + k] = v
    if w.gt_x is not None and w.gt_y is not None and w.gt_th is not None:
        # the phases are the controller's: split at the odometry's settling time (the truth
        # drifts away from odometry and may never settle, which is not the transient)
        split = out["odo_settling_time_s"]
        gm = pose_metrics(
            w.t, w.gt_x, w.gt_y, w.gt_th, w.ref_x, w.ref_y, w.ref_th, band_m,
            split_s=math.nan if split is None else float(split),
        )  # fmt: skip
        for k, v in gm.items():
            out["gt_" + k] = v
    else:
        for k in METRIC_NAMES:
            out["gt_" + k] = None
    out["duration_s"] = float(w.t[-1]) if len(w.t) else 0.0
    out["overshoot_cm"] = 100.0 * overshoot_m(w.e_y)
    if len(w.t) > 1:
        dt = np.diff(w.t)
        dt = np.where(dt > 0, dt, np.nan)
        rate = np.diff(w.omega_cmd) / dt
        out["omega_rate_rms"] = float(np.sqrt(np.nanmean(rate**2)))
    else:
        out["omega_rate_rms"] = 0.0
    if len(w.exec_us) and float(np.nanmax(w.exec_us)) > 0:
        out["exec_us_mean"] = float(np.nanmean(w.exec_us))
        out["exec_us_max"] = float(np.nanmax(np.maximum(w.exec_us, w.exec_max_us)))
    else:
        out["exec_us_mean"] = None
        out["exec_us_max"] = None
    return out


def log_metrics(
    path: str | Path, band_m: float = DEFAULT_BAND_M, wheelbase_m: float = 0.25
) -> dict[str, float | None]:
    """`window_metrics` of a log file written by `fuzzydrive run`, `log` or the experiment.

    ``wheelbase_m``: the robot's (its firmware's ``wheelbase``) for the commanded turn rate.
    """
    cols, meta = read_log(path)
    return window_metrics(window(cols, meta, wheelbase_m), band_m)
