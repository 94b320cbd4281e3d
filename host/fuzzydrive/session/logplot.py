"""The paper's Figure 9 panels of a session log: `plot_log`."""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzydrive.session.logfile import Columns, LogMeta, robot_time_s


def plot_log(cols: Columns, meta: LogMeta, title: str = "") -> Any:
    """The four panels as a matplotlib Figure (``fig.axes``: a, b, c, d, then c's right axis).

    Parameters
    ----------
    cols, meta
        From `read_log`.
    title : str
        Figure title.
    """
    # matplotlib only when a figure is drawn: it costs a second of start-up for every command
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure  # noqa: PLC0415

    if "t_ms" not in cols:
        raise ValueError("not a fuzzydrive log (no t_ms column; see docs/host-tools.md)")
    if len(cols["t_ms"]) == 0:
        raise ValueError("the log has no data rows")
    t = robot_time_s(cols)
    fig = Figure(figsize=(11, 8), layout="constrained")
    ax = fig.subplots(2, 2)
    a, b, c, d = ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1]
    x, y = cols["x_mm"] / 1000, cols["y_mm"] / 1000
    rx, ry = cols["ref_x_mm"] / 1000, cols["ref_y_mm"] / 1000
    # Odometry and ground truth often lie on each other: a wide solid line under a dashed one.
    a.plot(rx, ry, color="k", ls=":", lw=1.4, label="reference")
    a.plot(x, y, "C0", lw=2.2, alpha=0.7, label="odometry (robot)")
    gt = meta.has_ground_truth and bool(np.isfinite(cols["gt_x_um"]).any())
    if gt:
        gx, gy = cols["gt_x_um"] / 1e6, cols["gt_y_um"] / 1e6
        a.plot(gx, gy, "C3", ls="--", lw=1.1, label="ground truth (simulator)")
    a.set_aspect("equal", adjustable="datalim")
    a.set(xlabel="x [m]", ylabel="y [m]", title="(a) trajectory")
    a.legend(loc="best", fontsize=8)

    err = np.hypot(x - rx, y - ry) * 100
    b.plot(t, err, "C0", lw=2.2, alpha=0.7, label="position error (odometry)")
    b.plot(t, cols["e_y_mm"] / 10, "C2", ls="-.", lw=1.0, label="cross-track error e_y")
    if gt:
        b.plot(
            t,
            np.hypot(gx - rx, gy - ry) * 100,
            "C3",
            ls="--",
            lw=1.1,
            label="position error (ground truth)",
        )
    b.axhline(0, color="k", lw=0.5)
    b.set(xlabel="time [s]", ylabel="error [cm]", title="(b) tracking error")
    b.legend(loc="best", fontsize=8)

    # Kp and Kd are in rad/s, Ki in rad/s^2: Ki on its own axis at the right.
    lines = [
        *c.plot(t, cols["kp_milli"] / 1000, "C0", label="Kp [rad/s]"),
        *c.plot(t, cols["kd_milli"] / 1000, "C2", ls="--", label="Kd [rad/s]"),
    ]
    ci = c.twinx()
    lines += ci.plot(t, cols["ki_milli"] / 1000, "C1", ls="-.", label="Ki [rad/s²] (right axis)")
    c.set(xlabel="time [s]", ylabel="Kp, Kd [rad/s]", title="(c) scheduled gains")
    ci.set_ylabel("Ki [rad/s²]", color="C1")
    ci.tick_params(axis="y", colors="C1")
    c.legend(handles=lines, loc="best", fontsize=8)

    for name, lab, col, ls in (
        ("dkp_milli", "ΔKp", "C0", "-"),
        ("dki_milli", "ΔKi", "C1", "-."),
        ("dkd_milli", "ΔKd", "C2", "--"),
    ):
        d.plot(t, cols[name] / 1000, col, ls=ls, label=lab)
    d.set(xlabel="time [s]", ylabel="factor on the base gain [-]", title="(d) fuzzy scale factors")
    d.legend(loc="best", fontsize=8)

    seg = cols.get("segment")
    if seg is not None and len(seg) > 1:
        for i in np.nonzero(np.diff(seg))[0]:
            for axis in (b, c, d):
                axis.axvline(float(t[i + 1]), color="0.5", ls=":", lw=1)
    for axis in (b, c, d):
        axis.grid(alpha=0.3)
    a.grid(alpha=0.3)
    fig.suptitle(title)
    return fig
