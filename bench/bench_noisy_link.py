"""`fuzzydrive run` on a noisy link: how many of N attempts start and complete.

A simulated robot on a pty (``fuzzydrive sim``, in real time), behind
:class:`fuzzydrive_sim.faults.FaultyLink` dropping and corrupting bytes each way (1 % + 1 % by
default); each attempt is a separate ``fuzzydrive run`` process driving a 0.6 m line, with its
own fault seed. Prints one line an attempt and a JSON object last.
Run: ``.venv/bin/python bench/bench_noisy_link.py [--attempts 20]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from fuzzydrive_sim.faults import FaultyLink
from fuzzydrive_sim.robot import build_robot
from fuzzydrive_sim.server import PtyServer

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--attempts", type=int, default=20)
    ap.add_argument("--drop", type=float, default=0.01)
    ap.add_argument("--corrupt", type=float, default=0.01)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="fd-noisy-"))
    server = PtyServer(build_robot(seed=1), speed=1.0, link=tmp / "robot")
    thread = threading.Thread(target=server.serve, daemon=True)
    thread.start()
    completed = 0
    walls: list[float] = []
    try:
        for attempt in range(args.attempts):
            with FaultyLink(
                str(tmp / "robot"), drop=args.drop, corrupt=args.corrupt, seed=attempt
            ) as proxy:
                t0 = time.monotonic()
                proc = subprocess.run(
                    [
                        sys.executable,
                        "-m",
                        "fuzzydrive",
                        "run",
                        "--port",
                        proxy.path,
                        "-t",
                        "line",
                        "--length",
                        "0.6",
                        "--speed",
                        "0.3",
                        "-o",
                        str(tmp / "run.csv"),
                        "-q",
                    ],
                    capture_output=True,
                    text=True,
                    check=False,
                    cwd=ROOT,
                    timeout=120,
                )
                wall = time.monotonic() - t0
            ended = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ""
            ok = proc.returncode == 0
            completed += ok
            walls.append(wall)
            print(f"attempt {attempt + 1:2d}: exit {proc.returncode}, {wall:.1f} s: {ended}")
    finally:
        server.stop()
        thread.join(5)
        server.close()
    print(
        json.dumps(
            {
                "attempts": args.attempts,
                "completed": completed,
                "drop": args.drop,
                "corrupt": args.corrupt,
                "wall_s_mean": round(sum(walls) / len(walls), 2),
            }
        )
    )
    return 0 if completed >= args.attempts * 19 // 20 else 1


if __name__ == "__main__":
    sys.exit(main())
