"""Metric functions against hand-computed cases."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.experiment import metrics as M
from fuzzydrive.session.logfile import LogWriter, telemetry_columns


def test_straight_line_constant_offset() -> None:
    t = np.arange(0, 10, 0.02)
    rx = 0.2 * t
    ry = np.zeros_like(t)
    m = M.pose_metrics(t, rx, ry + 0.10, np.zeros_like(t), rx, ry, np.zeros_like(t), 0.05)
    for k in ("avg_error_cm", "max_error_cm", "rms_error_cm", "steady_state_error_cm"):
        assert m[k] == pytest.approx(10.0, abs=1e-9)
    for k in ("path_dist_avg_cm", "path_dist_max_cm", "path_dist_rms_cm"):
        assert m[k] == pytest.approx(10.0, abs=1e-9)
    assert math.isnan(m["settling_time_s"])  # 10 cm never inside a 5 cm band
    assert m["angular_dev_deg"] == 0.0
    m2 = M.pose_metrics(t, rx, ry + 0.10, np.zeros_like(t), rx, ry, np.zeros_like(t), 0.2)
    assert m2["settling_time_s"] == 0.0


def test_late_robot_time_error_but_on_path() -> None:
    """Behind the reference by 5 cm on the line: position error 5 cm, distance to path 0."""
    t = np.arange(0, 10, 0.02)
    rx = 0.2 * t
    z = np.zeros_like(t)
    x = np.maximum(rx - 0.05, 0.0)  # held at the start until the reference is 5 cm ahead
    m = M.pose_metrics(t, x, z, z, rx, z, z)
    assert m["max_error_cm"] == pytest.approx(5.0)
    assert m["path_dist_max_cm"] == pytest.approx(0.0, abs=1e-9)


def test_circle_known_radial_error() -> None:
    phi = np.linspace(0, 2 * np.pi, 2000)
    t = phi / (0.2 / 0.5)
    rx, ry = 0.5 * np.sin(phi), 0.5 * (1 - np.cos(phi))  # the core's CCW circle from the origin
    rth = phi
    # 5 cm outside the circle (centre (0, 0.5)), same phase
    x, y = 0.55 * np.sin(phi), 0.5 - 0.55 * np.cos(phi)
    m = M.pose_metrics(t, x, y, rth, rx, ry, rth)
    assert m["avg_error_cm"] == pytest.approx(5.0, abs=1e-9)
    assert m["rms_error_cm"] == pytest.approx(5.0, abs=1e-9)
    # chords of a 2000-vertex polyline: sagitta 0.5 * (1 - cos(pi/2000)) ~ 0.6 um
    assert m["path_dist_avg_cm"] == pytest.approx(5.0, abs=1e-3)
    assert m["path_dist_max_cm"] == pytest.approx(5.0, abs=1e-3)


def test_polyline_fast_path_matches_brute_force(monkeypatch: pytest.MonkeyPatch) -> None:
    th = np.linspace(0, 2 * np.pi, 900)
    path = np.column_stack([0.5 * np.cos(th), 0.5 * np.sin(th)])
    rng = np.random.default_rng(1)
    p = rng.normal(size=(700, 2)) * 0.4
    fast = M.distance_to_polyline(p[:, 0], p[:, 1], path)
    monkeypatch.setattr(M, "BRUTE_FORCE_PAIRS", 10**9)
    slow = M.distance_to_polyline(p[:, 0], p[:, 1], path)
    np.testing.assert_allclose(fast, slow, atol=1e-12)
    # a point beyond a segment's end is measured to the end vertex
    seg = np.array([[0.0, 0.0], [1.0, 0.0]])
    d = M.distance_to_polyline(np.array([2.0, 0.5]), np.array([0.0, -0.25]), seg)
    np.testing.assert_allclose(d, [1.0, 0.25])


def test_settling_time_edge_cases() -> None:
    t = np.arange(6) * 1.0
    band = 0.05
    assert M.settling_time(t, np.full(6, 0.01), band) == 0.0  # inside from the start
    assert math.isnan(M.settling_time(t, np.array([0.2, 0, 0, 0, 0, 0.06]), band))  # ends out
    # in, out, back in: the LAST entry counts
    assert M.settling_time(t, np.array([0.2, 0.01, 0.2, 0.01, 0.01, 0.01]), band) == 3.0
    # exactly on the band is inside
    assert M.settling_time(t, np.array([0.2, 0.05, 0.05, 0.05, 0.05, 0.05]), band) == 1.0
    assert math.isnan(M.settling_time(t[:0], np.array([]), band))
    # NaN samples count as outside
    assert M.settling_time(t, np.array([0, np.nan, 0, 0, 0, 0]), band) == 2.0
    # time is relative to the window's start
    assert M.settling_time(t + 10, np.array([0.2, 0.2, 0, 0, 0, 0]), band) == 2.0


def test_steady_state_last_quarter() -> None:
    t = np.linspace(0.0, 8.0, 801)
    e = t.copy()  # mean over t in [6, 8] = 7
    assert M.steady_state(t, e) == pytest.approx(7.0, abs=1e-9)


def test_heading_error_wraps() -> None:
    t = np.array([0.0, 1.0])
    z = np.zeros(2)
    m = M.pose_metrics(t, z, z, np.full(2, -3.1), z, z, np.full(2, 3.1))
    assert m["angular_dev_deg"] == pytest.approx(math.degrees(2 * math.pi - 6.2), abs=1e-9)


def test_overshoot() -> None:
    assert M.overshoot_m(np.array([-0.22, -0.1, 0.0, 0.03, 0.01, -0.005])) == pytest.approx(0.03)
    assert M.overshoot_m(np.array([-0.22, -0.1, -0.01])) == 0.0
    assert M.overshoot_m(np.zeros(3)) == 0.0


def _write_log(
    path: Path, ground_truth: bool, truth_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> None:
    """Odometry 3 cm left of a straight reference; the truth starts there too and drifts to
    9 cm by the end (mean 6 cm). ``truth_offset`` (x [m], y [m], heading [rad]) moves the whole
    true path, as the drift of earlier runs on the same robot does."""
    cols = telemetry_columns(ground_truth=ground_truth)
    w = LogWriter(path, cols, {"run": "synthetic"})
    for k in range(-5, 501):
        running = k >= 0
        t = max(k, 0) * 0.02
        row: dict[str, float | int | None] = {c.name: 0 for c in cols}
        row.update(
            host_time_s=0.02 * (k + 5),
            t_ms=20 * (k + 5),
            traj_state=1 if running else 0,
            ref_x_mm=round(200 * t),
            x_mm=round(200 * t),
            y_mm=30,  # 3 cm to the left of the line, odometry
            exec_us=0,
        )
        if ground_truth:
            gx, gy = 0.2 * t, 0.03 + 0.006 * t
            ox, oy, oth = truth_offset
            c, s_ = math.cos(oth), math.sin(oth)
            row.update(
                gt_t_ms=20 * (k + 5),
                gt_x_um=round(1e6 * (ox + c * gx - s_ * gy)),
                gt_y_um=round(1e6 * (oy + s_ * gx + c * gy)),
                gt_theta_urad=round(1e6 * oth),
            )
        w.row(row)
    w.close({"rows": 506})


def test_log_metrics_odometry_and_truth(tmp_path: Path) -> None:
    p = tmp_path / "a.csv"
    _write_log(p, ground_truth=True)
    m = M.log_metrics(p)
    assert m["odo_avg_error_cm"] == pytest.approx(3.0)
    assert m["gt_avg_error_cm"] == pytest.approx(6.0)
    assert m["odo_settling_time_s"] == 0.0
    assert m["gt_settling_time_s"] is not None and math.isnan(m["gt_settling_time_s"])
    assert m["duration_s"] == pytest.approx(10.0)
    assert m["exec_us_mean"] is None  # the simulator's host build reports 0: n/a, not 0
    # the same run after earlier ones drifted the robot's odometry: the truth, measured from
    # where this run started, gives the same figures
    p3 = tmp_path / "c.csv"
    _write_log(p3, ground_truth=True, truth_offset=(1.5, -0.7, 0.4))
    assert M.log_metrics(p3)["gt_avg_error_cm"] == pytest.approx(6.0, abs=0.01)
    p2 = tmp_path / "b.csv"
    _write_log(p2, ground_truth=False)
    m2 = M.log_metrics(p2)
    assert m2["odo_avg_error_cm"] == pytest.approx(3.0)
    assert m2["gt_avg_error_cm"] is None


def test_nan_cells_drop_only_their_sample() -> None:
    """An empty cell (another harness's log, a torn row) drops that sample, not the metric."""
    t = np.arange(0, 2, 0.02)
    z = np.zeros_like(t)
    rx = 0.2 * t
    th = z.copy()
    th[10] = np.nan  # heading missing on one row: position metrics use it, heading ones not
    m = M.pose_metrics(t, rx, z + 0.01, th, rx, z, z)
    assert m["avg_error_cm"] == pytest.approx(1.0)
    assert m["angular_dev_deg"] == 0.0
    ref = rx.copy()
    ref[5] = np.nan  # the reference missing on one row: inside the band throughout
    m = M.pose_metrics(t, rx, z + 0.01, z, ref, z, z)
    assert m["avg_error_cm"] == pytest.approx(1.0)
    assert m["path_dist_avg_cm"] == pytest.approx(1.0)
    assert m["settling_time_s"] == 0.0


def test_overshoot_ignores_nan_samples() -> None:
    e_y = np.concatenate([-np.linspace(0.2, 0.0, 50), np.linspace(0.0, 0.03, 50)])
    e_y[70] = np.nan
    assert M.overshoot_m(e_y) == pytest.approx(0.03)
    e_y[0] = np.nan
    assert M.overshoot_m(e_y) == pytest.approx(0.03)


def test_turn_rate_smoothness_uses_the_robots_wheelbase(tmp_path: Path) -> None:
    """omega_cmd = (v_cmd_r - v_cmd_l) / b with the robot's b, not the paper robot's 0.25 m."""
    from fuzzydrive.experiment.runner import RunSpec, run_one
    from fuzzydrive.experiment.scenarios import make_scenarios
    from fuzzydrive.session.logfile import read_log

    robot = tmp_path / "narrow.toml"
    robot.write_text("[wheels]\nwheelbase_mm = 150.0\n")
    (sc,) = make_scenarios("line", 0.5)
    res = run_one(RunSpec(sc, "pid", 1, "nominal", tmp_path / "l.csv", robot=str(robot)))
    assert res.ok, res.error
    cols, meta = read_log(tmp_path / "l.csv")
    w = M.window(cols, meta, wheelbase_m=0.15)
    rate = np.diff(w.omega_cmd) / np.diff(w.t)
    assert res.metrics["omega_rate_rms"] == pytest.approx(float(np.sqrt(np.mean(rate**2))))


def test_dropped_frames_do_not_bias_the_averages() -> None:
    """Means are over time: losing most frames of the first second (where the error is large)
    must not make the average error look smaller than that of the complete log."""
    t = np.round(np.arange(0, 10, 0.02), 6)
    z = np.zeros_like(t)
    rx = 0.2 * t
    off = np.where(t < 1.0, 0.2, 0.01)  # 20 cm for a second, then 1 cm
    full = M.pose_metrics(t, rx, off, z, rx, z, z)
    keep = (t >= 1.0) | (np.arange(len(t)) % 10 == 0)  # 90 % of the first second lost
    lossy = M.pose_metrics(t[keep], rx[keep], off[keep], z[keep], rx[keep], z[keep], z[keep])
    for k in ("avg_error_cm", "rms_error_cm", "path_dist_avg_cm", "steady_state_error_cm"):
        # the 0.2 s hole at the step is split between its two samples (20 cm and 1 cm): 6 %
        # low here; the plain mean of the samples would be 59 % low (1.19 cm)
        assert lossy[k] == pytest.approx(full[k], rel=0.07), k
    assert full["avg_error_cm"] == pytest.approx(0.1 * 20 + 0.9 * 1, rel=0.01)


def test_an_outage_is_not_counted_as_observed_time() -> None:
    """A 3 s hole (port lost, reconnected) is not filled with the samples next to it."""
    t = np.concatenate([np.arange(0, 2, 0.02), 5.0 + np.arange(0, 2, 0.02)])
    z = np.zeros_like(t)
    off = np.where(t < 2.0, 0.02, 0.04)
    m = M.pose_metrics(t, t * 0.2, off, z, t * 0.2, z, z)
    assert m["avg_error_cm"] == pytest.approx(3.0, rel=0.01)


def _approach() -> tuple[np.ndarray, ...]:
    """A robot 20 cm left of a line closing in linearly, crossing at t = 2 s to 3 cm right,
    then 1 cm left from t = 4 s (band 5 cm: settled at t = 1.5 s)."""
    t = np.arange(0, 10.0 + 1e-9, 0.02)
    y = np.where(t < 2.0, 0.2 * (1.0 - t / 2.0), np.where(t < 4.0, -0.03, 0.01))
    rx = 0.1 * t
    z = np.zeros_like(t)
    return t, rx, y, z, rx, z, z


def test_transient_and_steady_state_split_at_settling() -> None:
    m = M.pose_metrics(*_approach(), band_m=0.05)
    assert m["settling_time_s"] == pytest.approx(1.5, abs=0.021)
    # IAE over [0, 1.5 s] of 0.2 (1 - t/2): 0.1875 m s
    assert m["iae_transient_cm_s"] == pytest.approx(18.75, rel=0.02)
    assert m["overshoot_path_cm"] == pytest.approx(3.0, abs=1e-9)
    # after settling: the cross-track error is 5 -> 0 cm (0.5 s), 3 cm (2 s), 1 cm (6 s)
    assert m["steady_xte_mean_cm"] == pytest.approx(100 * 0.1325 / 8.5, rel=0.02)
    rms = 100 * math.sqrt((0.2**2 * 0.5**3 / 12 + 0.03**2 * 2 + 0.01**2 * 6) / 8.5)
    assert m["steady_xte_rms_cm"] == pytest.approx(rms, rel=0.03)
    # the composite (paper's) average error covers both phases
    assert m["avg_error_cm"] > m["steady_xte_mean_cm"]


def test_a_run_that_never_settles_has_no_steady_state() -> None:
    t, x, y, th, rx, ry, rth = _approach()
    y = y + 0.1  # 10 cm further left: ends 11 cm off, outside the band
    m = M.pose_metrics(t, x, y, th, rx, ry, rth, band_m=0.05)
    assert math.isnan(m["settling_time_s"])
    assert math.isnan(m["steady_xte_mean_cm"]) and math.isnan(m["steady_xte_rms_cm"])
    # the transient is the whole window: IAE = the average error x the duration
    assert m["iae_transient_cm_s"] == pytest.approx(m["avg_error_cm"] * 10.02, rel=1e-9)
    assert m["overshoot_path_cm"] == 0.0  # never crossed


def test_truth_phases_split_at_the_odometry_settling_time() -> None:
    """The truth drifts off with the odometry's error and never settles; its transient and
    steady-state figures still use the controller's (odometry's) phases."""
    t, x, y, th, rx, ry, rth = _approach()
    drift = 0.03 * t  # 3 cm/s sideways: 30 cm off at the end
    z = np.zeros_like(t)
    w = M.Window(
        t=t, ref_x=rx, ref_y=ry, ref_th=rth, x=x, y=y, th=th,
        gt_x=x, gt_y=y + drift, gt_th=th,
        exec_us=z, exec_max_us=z, omega_cmd=z, e_y=y,
    )  # fmt: skip
    m = M.window_metrics(w, band_m=0.05)
    assert m["odo_settling_time_s"] == pytest.approx(1.5, abs=0.021)
    assert m["gt_settling_time_s"] is not None and math.isnan(m["gt_settling_time_s"])
    gt_only = M.pose_metrics(t, x, y + drift, th, rx, ry, rth, band_m=0.05)
    assert gt_only["iae_transient_cm_s"] > 100  # own split: the whole drifting window
    assert m["gt_iae_transient_cm_s"] is not None and m["gt_iae_transient_cm_s"] < 25
    assert m["gt_steady_xte_mean_cm"] is not None and math.isfinite(m["gt_steady_xte_mean_cm"])
