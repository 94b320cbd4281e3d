"""Wall time of the full experiment: 30 seeds x 3 controllers x 2 paths x 4 disturbances.

    .venv/bin/python bench/bench_experiment.py            # --jobs 2, prints the figures
    .venv/bin/python bench/bench_experiment.py --seeds 5  # a quicker look

Every run goes through the same path as `fuzzydrive experiment`: a `sim://` port, the
recorder's CSV, `read_log`, the metrics. Target: under 3 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from fuzzydrive.experiment.core import Plan, run_experiment
from fuzzydrive.experiment.runner import DISTURBANCES
from fuzzydrive.experiment.runner import PAPER_CONTROLLERS as CONTROLLERS
from fuzzydrive.experiment.scenarios import make_scenarios

TARGET_S = 180.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--logs", type=Path, default=None, help="keep the logs here (default: tmp)")
    args = ap.parse_args()
    scenarios = make_scenarios("all")
    with tempfile.TemporaryDirectory(prefix="fd-bench-exp-") as tmp:
        plan = Plan(
            scenarios,
            list(CONTROLLERS),
            list(DISTURBANCES),
            list(range(1, args.seeds + 1)),
            args.logs or Path(tmp),
        )
        n = len(plan.specs())
        t0 = time.perf_counter()
        agg, _ = run_experiment(plan, jobs=args.jobs, progress=sys.stderr)
        wall = time.perf_counter() - t0
    sim_s = sum(
        c["metrics"]["duration_s"]["mean"] * c["metrics"]["duration_s"]["n"] for c in agg["cells"]
    )
    print(
        f"experiment: {args.seeds} seeds x {len(CONTROLLERS)} controllers x {len(scenarios)} "
        f"paths x {len(DISTURBANCES)} disturbances = {n} runs ({agg['failed_runs']} failed)"
    )
    print(
        f"wall time  : {wall:.1f} s on --jobs {args.jobs} ({os.cpu_count()} CPUs visible); "
        f"{wall / n * args.jobs:.3f} s per run per worker; {sim_s:.0f} s simulated "
        f"({sim_s / wall:.0f}x real time)"
    )
    print(f"target     : < {TARGET_S:.0f} s -> {'met' if wall < TARGET_S else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
