"""A seed sweep on all cores: with concurrent.futures (threads: wingflock releases the GIL
while it runs), and with dask.distributed on a LocalCluster (the same code then runs on a
cluster's scheduler). Both give the same numbers as wingflock.run_many.

    python3 examples/python/seed_sweep.py --seeds 16
"""
import argparse
import concurrent.futures
from pathlib import Path

import numpy as np

import wingflock

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "paper" / "case2.yaml"


def kappa_bar(seed, duration=None):
    overrides = {"simulation.duration": duration} if duration else None
    return wingflock.run(SCENARIO, method="proposed", seed=seed, states_every=0,
                         overrides=overrides).metrics["kappa_bar"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=16)
    parser.add_argument("--duration", type=float, help="seconds of flight (default: the paper's)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    seeds = list(range(1, args.seeds + 1))

    with concurrent.futures.ThreadPoolExecutor(args.workers) as pool:
        threaded = list(pool.map(kappa_bar, seeds, [args.duration] * len(seeds)))
    print(f"concurrent.futures: kappa_bar mean {np.mean(threaded):.5f} over {len(seeds)} seeds")

    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        futures = client.map(kappa_bar, seeds, duration=args.duration)
        distributed = client.gather(futures)
    print(f"dask.distributed:   kappa_bar mean {np.mean(distributed):.5f} over {len(seeds)} seeds")

    batch = [r.metrics["kappa_bar"] for r in wingflock.run_many(
        seeds, scenario=SCENARIO, method="proposed", states_every=0,
        overrides={"simulation.duration": args.duration} if args.duration else None)]
    assert threaded == distributed == batch, "the three ways disagree"
    print("all three agree, bit for bit")


if __name__ == "__main__":
    main()
