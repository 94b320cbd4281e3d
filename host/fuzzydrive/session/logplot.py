"""The paper's Figure 9 panels of a session log: `plot_log`."""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzydrive.session.logfile import Columns, LogMeta, robot_time_s


def plot_log(cols: Columns, meta: LogMeta, title: str = "") -> Any:
    """The four panels as a matplotlib Figure (axes in ``fig.axes``: a, b, c, d).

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
    a.plot(rx, ry, "k--", lw=1.2, label="reference")
    a.plot(x, y, "C0", lw=1.2, label="odometry (robot)")
    gt = meta.has_ground_truth and bool(np.isfinite(cols["gt_x_um"]).any())
    if gt:
        gx, gy = cols["gt_x_um"] / 1e6, cols["gt_y_um"] / 1e6
        a.plot(gx, gy, "C3", lw=1.0, alpha=0.8, label="ground truth (simulator)")
    a.set_aspect("equal", adjustable="datalim")
    a.set(xlabel="x [m]", ylabel="y [m]", title="(a) trajectory")
    a.legend(loc="best", fontsize=8)

    err = np.hypot(x - rx, y - ry) * 100
    b.plot(t, err, "C0", label="position error (odometry)")
    b.plot(t, cols["e_y_mm"] / 10, "C2", lw=0.8, alpha=0.8, label="cross-track e_y")
    if gt:
        b.plot(t, np.hypot(gx - rx, gy - ry) * 100, "C3", lw=0.8, label="position error (truth)")
    b.axhline(0, color="k", lw=0.5)
    b.set(xlabel="time [s]", ylabel="error [cm]", title="(b) tracking error")
    b.legend(loc="best", fontsize=8)

    for name, lab, col in (
        ("kp_milli", "Kp", "C0"),
        ("ki_milli", "Ki", "C1"),
        ("kd_milli", "Kd", "C2"),
    ):
        c.plot(t, cols[name] / 1000, col, label=lab)
    c.set(xlabel="time [s]", ylabel="gain", title="(c) scheduled gains")
    c.legend(loc="best", fontsize=8)

    for name, lab, col in (
        ("dkp_milli", "ΔKp", "C0"),
        ("dki_milli", "ΔKi", "C1"),
        ("dkd_milli", "ΔKd", "C2"),
    ):
        d.plot(t, cols[name] / 1000, col, label=lab)
    d.set(xlabel="time [s]", ylabel="scale factor", title="(d) fuzzy scale factors")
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
