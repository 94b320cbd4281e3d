"""Figures and numbers of docs/simulator.md: motor step, circle runs against odometry and truth.

Run: ``.venv/bin/python bench/sim_figures.py --out docs/figures`` (about 10 s).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bench_sim import commands
from fuzzydrive.protocol import DEFAULT as CODEC
from fuzzydrive_sim.plant import Plant, RobotParams, apply_disturbance
from fuzzydrive_sim.robot import SimRobot, build_robot


def motor_step(out: Path) -> None:
    p = apply_disturbance(RobotParams(), "nominal")
    pl = Plant(p, np.random.Generator(np.random.PCG64(1)))
    m = p.motor
    t, w, c = [0.0], [0.0], [0]
    for k in range(1, 26):
        pl.advance(180, 180)
        t.append(k * 0.02)
        w.append(float(pl.omega[0]) * 60 / (2 * math.pi))
        c.append(pl.encoder_counts()[0])
    v = 180 / 255 * pl.v_full
    w_ss = pl.k_rad_s_v[0] * (v - m.coulomb_v) * 60 / (2 * math.pi)
    tt = np.linspace(0, 0.5, 400)
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(tt, w_ss * (1 - np.exp(-tt / m.tau_s)), "-", label="analytic first order")
    ax.plot(t, w, "o", ms=3, label="plant, end of each 20 ms tick")
    enc_rpm = np.diff(c) / 360 / 0.02 * 60
    ax.step(t[1:], enc_rpm, where="pre", label="encoder counts / tick (what the core sees)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("wheel speed [rev/min]")
    ax.set_title(f"Open-loop step, duty 180/255, {p.driver.type}, tau = {m.tau_s * 1000:.0f} ms")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "sim-motor-step.png", dpi=110)
    plt.close(fig)
    print(f"motor step: steady state {w_ss:.1f} rev/min ({w_ss / 60 * math.pi * 85:.0f} mm/s)")


def run_kept_alive(r: SimRobot, seconds: float) -> bytes:
    """Run ``seconds`` with a STATUS_REQUEST every 0.2 s, as a host does (the robot's
    host_timeout disarms one whose host has gone quiet)."""
    out = []
    for k in range(math.ceil(seconds / 0.2 - 1e-9)):
        r.receive(CODEC.encode_frame("STATUS_REQUEST", (10 + k) & 0xFF))
        out.append(r.run(min(0.2, seconds - 0.2 * k)))
    return b"".join(out)


def circle(disturbance: str, seed: int, laps: float) -> dict[str, np.ndarray]:
    r = build_robot(seed=seed, disturbance=disturbance)
    r.receive(commands())
    seconds = laps * 2 * math.pi * 0.5 / 0.2
    msgs = CODEC.decode_frames(r.take_boot() + run_kept_alive(r, seconds))
    tlm = [m for m in msgs if m.name == "TELEMETRY"]
    # the truth of the telemetry's instants (a telemetry frame the UART budget dropped has none)
    by_t = {m["t_ms"]: m for m in msgs if m.name == "SIM_GROUND_TRUTH"}
    tlm = [m for m in tlm if m["t_ms"] in by_t]
    gt = [by_t[m["t_ms"]] for m in tlm]
    return {
        "t": np.array([m["t_ms"] for m in tlm]) / 1000,
        "ox": np.array([m["x_mm"] for m in tlm]) / 1000,
        "oy": np.array([m["y_mm"] for m in tlm]) / 1000,
        "rx": np.array([m["ref_x_mm"] for m in tlm]) / 1000,
        "ry": np.array([m["ref_y_mm"] for m in tlm]) / 1000,
        "gx": np.array([m["x_um"] for m in gt]) / 1e6,
        "gy": np.array([m["y_um"] for m in gt]) / 1e6,
    }


def circles(out: Path, laps: float) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(11, 4.4))
    for ax, dist in zip(axes, ("nominal", "slip", "odobias"), strict=True):
        d = circle(dist, seed=1, laps=laps)
        e_odo = np.hypot(d["ox"] - d["rx"], d["oy"] - d["ry"])
        e_gt = np.hypot(d["gx"] - d["rx"], d["gy"] - d["ry"])
        n = len(d["t"])
        last = slice(n - n // 4, n)
        every = max(1, n // 16)
        ax.plot(d["rx"], d["ry"], color="0.2", lw=3.0, alpha=0.3, label="reference")
        odo = {"color": "#0072B2", "ls": "-", "marker": "o", "markevery": (0, every)}
        ax.plot(d["ox"], d["oy"], lw=1.2, ms=4, label="odometry (what the controller sees)", **odo)
        gt = {"color": "#D55E00", "ls": "--", "marker": "^", "markevery": (every // 2, every)}
        ax.plot(d["gx"], d["gy"], lw=1.2, ms=4, label="ground truth (what a pen would draw)", **gt)
        ax.set_aspect("equal")
        ax.set(xlabel="x [m]", ylabel="y [m]")
        ax.set_title(
            f"{dist}: mean err odo {e_odo.mean() * 100:.1f} cm, truth {e_gt.mean() * 100:.1f} cm",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
        print(
            f"circle {dist:8s} {laps:g} laps: position error vs reference, mean / max / last-25 % "
            f"mean: odometry {e_odo.mean() * 1000:.1f} / {e_odo.max() * 1000:.1f} / "
            f"{e_odo[last].mean() * 1000:.1f} mm; truth {e_gt.mean() * 1000:.1f} / "
            f"{e_gt.max() * 1000:.1f} / {e_gt[last].mean() * 1000:.1f} mm"
        )
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="lower center",
        ncol=3,
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, 0.0),
    )
    fig.suptitle(f"Hybrid controller, circle r = 0.5 m at 0.2 m/s, {laps:g} laps, seed 1")
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(out / "sim-circle.png", dpi=110)
    plt.close(fig)


def odobias_drift() -> None:
    """Truth drift per lap with a 1 % diameter difference (≈ 7 cm per lap for 1 %)."""
    r = build_robot(seed=1, disturbance="nominal", overrides=["wheels.diameter_error_right=0.01"])
    r.receive(commands())
    lap_s = 2 * math.pi * 0.5 / 0.2
    msgs = CODEC.decode_frames(r.take_boot() + run_kept_alive(r, 2 * lap_s))
    by_t = {m["t_ms"]: m for m in msgs if m.name == "SIM_GROUND_TRUTH"}
    tlm = [m for m in msgs if m.name == "TELEMETRY" and m["t_ms"] in by_t]
    gt = [by_t[m["t_ms"]] for m in tlm]
    for lap in (1, 2):
        k = min(round(lap * lap_s * 50), len(gt) - 1)
        dx = gt[k]["x_um"] / 1000 - tlm[k]["x_mm"]
        dy = gt[k]["y_um"] / 1000 - tlm[k]["y_mm"]
        print(
            f"1 % diameter error: truth - odometry after {lap} lap(s): {math.hypot(dx, dy):.0f} mm"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--laps", type=float, default=2.0)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    motor_step(args.out)
    circles(args.out, args.laps)
    odobias_drift()
    return 0


if __name__ == "__main__":
    sys.exit(main())
