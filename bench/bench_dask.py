"""Wall time of one experiment on local Dask workers vs the same on a process pool.

    .venv/bin/python bench/bench_dask.py               # 720 runs: --dask local:2 vs --jobs 2
    .venv/bin/python bench/bench_dask.py --seeds 5     # a quicker look

The experiment is `fuzzydrive experiment --seeds 30 --disturbance every --controllers
pid,flc,hybrid` (both paths: 30 x 4 x 2 x 3 = 720 runs), run twice through the command itself
(a subprocess each, so both pay their start-up: the Dask side includes starting its local
scheduler and workers): once with ``--dask local:2``, once with ``--jobs 2``. Target: the Dask
time within 20 % of the process pool's. The figures of both must be the same (the simulator is
deterministic); the last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

TARGET_RATIO = 1.2


def run(extra: list[str], seeds: int, logs: Path) -> tuple[float, dict[str, Any]]:
    cmd = [sys.executable, "-m", "fuzzydrive", "experiment", "--seeds", str(seeds)]
    cmd += ["--disturbance", "every", "--controllers", "pid,flc,hybrid", "--scenario", "all"]
    cmd += ["--logs", str(logs), "--quiet", "--json", *extra]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    wall = time.perf_counter() - t0
    return wall, json.loads(out.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    w = args.workers
    with tempfile.TemporaryDirectory(prefix="fd-bench-dask-") as tmp:
        t_pool, agg_pool = run(["--jobs", str(w)], args.seeds, Path(tmp) / "pool")
        t_dask, agg_dask = run(["--dask", f"local:{w}"], args.seeds, Path(tmp) / "dask")
    n = agg_pool["runs"]
    same = agg_pool["cells"] == agg_dask["cells"]
    ratio = t_dask / t_pool
    print(f"experiment : {n} runs ({agg_pool['failed_runs']} + {agg_dask['failed_runs']} failed)")
    print(f"--jobs {w}    : {t_pool:.1f} s ({os.cpu_count()} CPUs visible)")
    print(f"--dask local:{w}: {t_dask:.1f} s (scheduler and workers started by the command)")
    print(
        f"ratio      : {ratio:.3f} (target <= {TARGET_RATIO}) -> "
        f"{'met' if ratio <= TARGET_RATIO else 'NOT met'}; same figures: {same}"
    )
    print(
        json.dumps(
            {
                "runs": n,
                "workers": w,
                "jobs_s": round(t_pool, 2),
                "dask_s": round(t_dask, 2),
                "ratio": round(ratio, 4),
                "target_ratio": TARGET_RATIO,
                "same_figures": same,
            }
        )
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
