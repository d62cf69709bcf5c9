"""Campaign engine cost: the same batch of short runs serially and on a local Dask cluster.

    python benchmarks/campaign.py [--runs 60] [--workers 2] [--duration 20] [--json]

The batch is ``--runs`` runs of the demo scenario (``--duration`` s each, every run its own
seed and start), as a campaign materialises them.  Printed, from one run of this script:

- ``speed_up``: serial wall time / cluster wall time for the batch (target on 2 cores:
  >= 1.8);
- ``overhead_per_run_s`` and ``overhead_fraction``: what Dask adds per run, the cluster's
  worker-seconds (workers x wall) less the time the runs themselves took on the workers,
  per run, and that over a run's mean serial wall time (target: <= 5 %);
- ``runs_per_hour`` on the cluster, and the cluster's start-up time (not in the above).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=60)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--duration", type=float, default=20.0, help="s of each demo run")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)

    from mjauv import _resources
    from mjauv.campaign import _task, campaign_from_dict, execute
    campaign = campaign_from_dict({
        "campaign": {"scenario": str(_resources.scenarios_dir() / "demo_leader_follower.toml"),
                     "runs": args.runs, "seed": 1, "duration": args.duration},
        "set": {"expect": {}},
        "perturb": {"vehicles": ["port", "starboard"], "start_radius": 3.0}})
    ident = execute.identity()
    tasks = [_task(campaign, i, ident) for i in range(campaign.total_runs)]
    execute.execute_run(tasks[0])                    # imports and caches, outside the timing

    serial_rows = []
    t0 = time.perf_counter()
    execute.run_serial(tasks, serial_rows.append)
    serial = time.perf_counter() - t0

    t0 = time.perf_counter()
    engine = execute.DaskEngine(workers=args.workers)
    engine.check_workers(ident)
    engine.client.run(execute.execute_run, tasks[0])   # warm each worker's imports
    startup = time.perf_counter() - t0
    cluster_rows = []
    t0 = time.perf_counter()
    engine.run(tasks, cluster_rows.append)
    cluster = time.perf_counter() - t0
    engine.close()

    n = len(tasks)
    mean_run = sum(r["wall_time_s"] for r in serial_rows) / n
    busy = sum(r["wall_time_s"] for r in cluster_rows)
    overhead = (args.workers * cluster - busy) / n
    same = sorted((r["run_id"], r.get("metric.formation_error_final")) for r in serial_rows) == \
        sorted((r["run_id"], r.get("metric.formation_error_final")) for r in cluster_rows)
    out = {"runs": n, "workers": args.workers, "run_duration_s": args.duration,
           "serial_wall_s": serial, "cluster_wall_s": cluster, "cluster_startup_s": startup,
           "speed_up": serial / cluster, "mean_run_wall_s": mean_run,
           "overhead_per_run_s": overhead, "overhead_fraction": overhead / mean_run,
           "runs_per_hour": 3600 * n / cluster, "serial_runs_per_hour": 3600 * n / serial,
           "same_rows": same}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{n} runs of the demo, {args.duration:g} s each; {args.workers} workers")
        print(f"  serial           {serial:7.2f} s  ({out['serial_runs_per_hour']:.0f} runs/h)")
        print(f"  local cluster    {cluster:7.2f} s  ({out['runs_per_hour']:.0f} runs/h; "
              f"start-up {startup:.1f} s, not counted)")
        print(f"  speed-up         {out['speed_up']:7.2f}   (target >= 1.8 on 2 cores)")
        print(f"  Dask overhead    {1e3 * overhead:7.2f} ms per run = "
              f"{100 * out['overhead_fraction']:.1f} % of a run's {1e3 * mean_run:.0f} ms "
              "(target <= 5 %)")
        print(f"  same rows        {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
