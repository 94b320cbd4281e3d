"""Figures of a rule base: membership functions of every variable and each output's surface."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fuzzydrive.fuzzy.engine import DEFAULT_POINTS, Engine
from fuzzydrive.fuzzy.membership import evaluate_mf
from fuzzydrive.fuzzy.model import FIS


def plot_fis(
    fis: FIS,
    out: str | Path,
    points: int = DEFAULT_POINTS,
    resolution: int = 61,
    units: dict[str, str] | None = None,
) -> None:
    """Draw the membership functions and each output's control surface into an image file.

    Two-input systems get a surface per output; one-input systems a curve per output; with more
    inputs the surface is taken over the first two with the others at mid-range. A .fis file
    has no units: ``units`` maps variable names to the unit text of their axes.
    """
    units = units or {}

    def label(name: str) -> str:
        return f"{name} [{units[name]}]" if name in units else name

    # matplotlib only when a figure is drawn (about a second of start-up otherwise)
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    engine = Engine(fis, points=points)
    mf_vars = [*fis.inputs] + ([] if fis.is_sugeno else [*fis.outputs])
    ncols = max(len(mf_vars), len(fis.outputs))
    fig = plt.figure(figsize=(4.2 * ncols, 8.2))
    for c, var in enumerate(mf_vars):
        ax = fig.add_subplot(2, ncols, c + 1)
        x = np.linspace(var.range[0], var.range[1], 401)
        styles = ["-", "--", "-.", ":"]
        for k, mf in enumerate(var.mfs):  # line styles too: tell the sets apart in grey
            ax.plot(x, evaluate_mf(mf.kind, mf.params, x), styles[k % 4], label=mf.name)
        role = "input" if c < len(fis.inputs) else "output"
        ax.set_title(f"{role} {var.name}")
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(label(var.name))
        ax.set_ylabel("membership degree μ")
        ax.grid(True, alpha=0.3)
        if var.mfs:  # MATLAB allows a variable without membership functions
            # above the axes, in one row: it covers no line
            ax.legend(
                fontsize=7,
                loc="lower center",
                bbox_to_anchor=(0.5, 1.08),
                ncol=min(len(var.mfs), 7),
                frameon=False,
                handlelength=1.6,
                columnspacing=0.8,
            )
    mids = [(v.range[0] + v.range[1]) / 2 for v in fis.inputs]
    for o, var in enumerate(fis.outputs):
        if len(fis.inputs) == 1:
            ax = fig.add_subplot(2, ncols, ncols + o + 1)
            x = np.linspace(fis.inputs[0].range[0], fis.inputs[0].range[1], 401)
            ax.plot(x, engine.batch(x.reshape(-1, 1))[:, o])
            ax.set_xlabel(label(fis.inputs[0].name))
            ax.set_ylabel(label(var.name))
            ax.set_title(f"{var.name}({fis.inputs[0].name})")
            ax.grid(True, alpha=0.3)
            continue
        ax3 = fig.add_subplot(2, ncols, ncols + o + 1, projection="3d")
        a = np.linspace(*fis.inputs[0].range, resolution)
        b = np.linspace(*fis.inputs[1].range, resolution)
        aa, bb = np.meshgrid(a, b, indexing="ij")
        pts = np.tile(np.array(mids), (aa.size, 1))
        pts[:, 0] = aa.ravel()
        pts[:, 1] = bb.ravel()
        zz = engine.batch(pts)[:, o].reshape(aa.shape)
        ax3.plot_surface(aa, bb, zz, cmap="viridis", linewidth=0, antialiased=True)
        ax3.set_xlabel(label(fis.inputs[0].name))
        ax3.set_ylabel(label(fis.inputs[1].name))
        ax3.set_zlabel(label(var.name))
        ax3.set_title(f"surface {var.name}")
    fig.suptitle(f"{fis.name}: {fis.type}, {fis.defuzz_method}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
