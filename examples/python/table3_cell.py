"""One cell of the paper's Table 3 over many seeds: both methods on one case, the run-level
metrics with 95 % bootstrap intervals, and a figure of the tracking errors over time.

    python3 examples/python/table3_cell.py --case case1 --seeds 20 --out table3-case1.png
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

import wingflock

ROOT = Path(__file__).resolve().parents[2]
METRICS = [("kappa_bar", "kappa_bar"), ("e_q_bar", "e_q_bar [m]"), ("e_h_bar", "e_h_bar [m]"),
           ("Lambda", "Lambda")]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="case1", choices=["case1", "case2"])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--duration", type=float, help="seconds of flight (default: the paper's)")
    parser.add_argument("--out", default="table3-cell.png", help="the figure to write")
    args = parser.parse_args()

    overrides = {"simulation.duration": args.duration} if args.duration else None
    scenario = wingflock.load_scenario(ROOT / "scenarios" / "paper" / f"{args.case}.yaml", overrides)
    results = {m: wingflock.run_many(range(1, args.seeds + 1), scenario=scenario, method=m)
               for m in ("normal", "proposed")}

    print(f"{args.case}, {args.seeds} seeds: mean [95 % interval]")
    for key, label in METRICS:
        cells = []
        for method, runs in results.items():
            x = np.array([r.metrics[key] for r in runs])
            # A percentile bootstrap stays within what the metric can be (Lambda in [0, 1]).
            ci = stats.bootstrap((x,), np.mean, method="percentile", random_state=1).confidence_interval
            cells.append(f"{method} {x.mean():.4g} [{ci.low:.4g}, {ci.high:.4g}]")
        print(f"  {label:12s} " + "   ".join(cells))

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for method, runs in results.items():
        t = runs[0].series["t"]
        for ax, key, unit in zip(axes, ("e_q", "e_h"), ("m", "m")):
            values = np.array([r.series[key] for r in runs])
            line, = ax.plot(t, values.mean(axis=0), label=method)
            ax.fill_between(t, *np.percentile(values, [10, 90], axis=0), color=line.get_color(), alpha=0.2)
            ax.set_ylabel(f"{key} [{unit}]")
    axes[0].legend(title=f"mean, 10-90 % of {args.seeds} seeds")
    axes[1].set_xlabel("t [s]")
    fig.suptitle(f"Tracking errors, {args.case}")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
