#!/usr/bin/python3
"""Fit the paper's unstated details to its Table 3 (docs/reproduction.md, "What the paper's setup
would have to be").

Each Optuna trial picks a candidate setup, runs both paper cases under both methods over
--seeds seeds through the Python package, and scores the 16 cells of Table 3 against the paper:

    distance = mean over the 16 cells of log(ours / paper)^2,

with Lambda taken as its complement, the share of time disconnected, floored at 0.5 %
(log((1 - Lambda + 0.005) / (1 - Lambda_paper + 0.005))): Lambda is near 1 in both, and what
the paper reports is how often the network breaks. The factors:

- eq16_rate_term: eq. 16's undefined tau_i (exact | one | none; vehicle.eq16_rate_term);
- table2: Table 2's gains of the local-average tracking, as read (c_ql = 2, c_pl = 1) or as its
  symbol list suggests (c_ql = 1, c_pl = 2);
- step_height: case 1's altitude steps (+h, 0, -h about 100 m at t = 25, 40, 65 s), 10-50 m;
- c_o: the improved APF's gain, 0.25-16 (log scale);
- tower_radius: the two towers' radius, 4-16 m;
- table1: Table 1's altitude time constants [tau_hdot, tau_h] as printed, [0.3, 1] s, or swapped;
- case1_towers: case 1's towers where the project puts them (x = 200 m, met at t = 18 s) or at
  the first corner (x = 260 m), where the paper's figure captions place the encounter (t = 25 s).

The sampler (TPE) has a fixed seed, so the search is reproducible. Writes into --out:
trials.csv (every trial: factors, distance, claims held, the 16 means), best.md (the best
candidates beside the paper, with the paper's claims for each), sensitivity.csv (each cell
against each factor over the trials), and case1.yaml / case2.yaml of the best candidate.

    studies/paper_fit.py --trials 60 --seeds 20 --out runs/paper-fit
"""
import argparse
import csv
import math
from pathlib import Path

import warnings

import numpy as np

import wingflock

ROOT = Path(__file__).resolve().parents[1]
PAPER = {(c["case"], c["method"]): c for c in wingflock.paper_table3()}
METRICS = ["kappa_bar", "e_q_bar", "e_h_bar", "Lambda"]
CASES = ["case1", "case2"]
METHODS = ["normal", "proposed"]
TABLE2 = {"as-read": (2.0, 1.0), "symbol-list": (1.0, 2.0)}
TABLE1 = {"as-printed": (0.3, 1.0), "swapped": (1.0, 0.3)}  # (tau_hd, tau_h) [s]
TOWERS_X = {"project": 200.0, "corner": 260.0}  # case 1's towers at y = +-30 m


def overrides_of(params, case):
    """The scenario keys a candidate sets in one case."""
    c_ql, c_pl = TABLE2[params["table2"]]
    tau_hd, tau_h = TABLE1[params["table1"]]
    o = {
        "vehicle.eq16_rate_term": params["eq16_rate_term"],
        "vehicle.tau_hd": tau_hd,
        "vehicle.tau_h": tau_h,
        "control.altitude_consensus.c_ql": c_ql,
        "control.altitude_consensus.c_pl": c_pl,
        "control.lm_apf.c_o": params["c_o"],
    }
    if case == "case1":
        h = params["step_height"]
        o["leader.altitude_steps"] = [{"t": 25, "h": 100 + h}, {"t": 40, "h": 100}, {"t": 65, "h": 100 - h}]
        for k, y in ((0, 30.0), (1, -30.0)):
            o[f"obstacles.{k}.radius"] = params["tower_radius"]
            o[f"obstacles.{k}.axis"] = [TOWERS_X[params["case1_towers"]], y]
    return o


def cell_error(metric, ours, paper):
    if metric == "Lambda":
        return math.log((1.0 - ours + 0.005) / (1.0 - paper + 0.005))
    return math.log(max(ours, 1e-9) / paper)


def claims(means):
    """The paper's claims, per case: the proposed method has the lower kappa_bar and e_q_bar and
    the higher e_h_bar and Lambda."""
    held = {}
    for case in CASES:
        n, p = means[(case, "normal")], means[(case, "proposed")]
        held[f"{case}.kappa"] = p["kappa_bar"] < n["kappa_bar"]
        held[f"{case}.e_q"] = p["e_q_bar"] < n["e_q_bar"]
        held[f"{case}.e_h"] = p["e_h_bar"] > n["e_h_bar"]
        held[f"{case}.Lambda"] = p["Lambda"] > n["Lambda"]
    return held


def evaluate(params, seeds, duration=None):
    """The 16 means over the seeds, the distance and the claims of one candidate."""
    runs = []
    for case in CASES:
        o = overrides_of(params, case)
        if duration:
            o["simulation.duration"] = duration
        scenario = wingflock.load_scenario(ROOT / "scenarios" / "paper" / f"{case}.yaml", o)
        for method in METHODS:
            runs += [{"scenario": scenario, "method": method, "seed": s, "states_every": 0} for s in seeds]
    results = wingflock.run_many(runs)
    means, k = {}, 0
    for case in CASES:
        for method in METHODS:
            chunk = results[k:k + len(seeds)]
            k += len(seeds)
            means[(case, method)] = {m: float(np.mean([r.metrics[m] for r in chunk])) for m in METRICS}
    errors = [cell_error(m, means[cell][m], PAPER[cell][m]) for cell in means for m in METRICS]
    return means, float(np.mean(np.square(errors))), claims(means)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=60)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--sampler-seed", type=int, default=1)
    parser.add_argument("--duration", type=float, help="seconds of flight (default: the paper's; shorter only to try the script)")
    parser.add_argument("--out", default="runs/paper-fit")
    args = parser.parse_args()

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(1, args.seeds + 1))
    rows = []

    def objective(trial):
        params = {
            "eq16_rate_term": trial.suggest_categorical("eq16_rate_term", ["exact", "one", "none"]),
            "table2": trial.suggest_categorical("table2", list(TABLE2)),
            "step_height": trial.suggest_float("step_height", 10.0, 50.0),
            "c_o": trial.suggest_float("c_o", 0.25, 16.0, log=True),
            "tower_radius": trial.suggest_float("tower_radius", 4.0, 16.0),
            "table1": trial.suggest_categorical("table1", list(TABLE1)),
            "case1_towers": trial.suggest_categorical("case1_towers", list(TOWERS_X)),
        }
        means, distance, held = evaluate(params, seeds, args.duration)
        rows.append({"trial": trial.number, **params, "distance": distance, "claims_held": sum(held.values()),
                     **{f"claim.{k}": int(v) for k, v in held.items()},
                     **{f"{c}.{m}.{x}": v for (c, m), cell in means.items() for x, v in cell.items()}})
        print(f"trial {trial.number}: distance {distance:.4f}, claims {sum(held.values())}/8, {params}", flush=True)
        return distance

    # The paper's reading (the defaults) is the first trial, so the search starts from it.
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=args.sampler_seed))
    study.enqueue_trial({"eq16_rate_term": "exact", "table2": "as-read", "step_height": 20.0, "c_o": 1.0,
                         "tower_radius": 8.0, "table1": "as-printed", "case1_towers": "project"})
    study.optimize(objective, n_trials=args.trials)

    with open(out / "trials.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)

    factors = ["eq16_rate_term", "table2", "step_height", "c_o", "tower_radius", "table1", "case1_towers"]
    cells = [f"{c}.{m}.{x}" for c in CASES for m in METHODS for x in METRICS]
    with open(out / "sensitivity.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["cell", "factor", "measure", "value"])
        for cell in cells:
            y = np.array([r[cell] for r in rows])
            for factor in factors:
                values = [r[factor] for r in rows]
                if isinstance(values[0], str):
                    # The spread of the cell's mean across the factor's levels.
                    levels = {v: y[[w == v for w in values]].mean() for v in set(values)}
                    writer.writerow([cell, factor, "range of level means", max(levels.values()) - min(levels.values())])
                else:
                    from scipy.stats import spearmanr

                    with warnings.catch_warnings():  # a cell constant over the trials has no rho
                        warnings.simplefilter("ignore")
                        rho = spearmanr(values, y).correlation if len(set(values)) > 1 else float("nan")
                    writer.writerow([cell, factor, "spearman rho", rho])

    ranked = sorted(rows, key=lambda r: r["distance"])
    default = rows[0]
    with open(out / "best.md", "w") as f:
        f.write(f"# The paper's Table 3 against candidate setups ({len(rows)} trials, {args.seeds} seeds each)\n\n")
        f.write("distance: mean squared log-ratio over the 16 cells (docs/reproduction.md)\n\n")
        f.write("| | distance | claims held | eq16 | table2 | step h [m] | c_o | tower r [m] | table1 | towers | "
                + " | ".join(f"{c} {m} {x}" for c in CASES for m in METHODS for x in METRICS) + " |\n")
        f.write("|---" * (10 + len(cells)) + "|\n")
        f.write("| paper | 0 | 8 | | | | | | | | " + " | ".join(f"{PAPER[(c, m)][x]:.3g}" for c in CASES for m in METHODS for x in METRICS) + " |\n")
        for label, r in [("default", default)] + [(f"best {k + 1}", r) for k, r in enumerate(ranked[:5])]:
            f.write(f"| {label} | {r['distance']:.3f} | {r['claims_held']} | {r['eq16_rate_term']} | {r['table2']} | "
                    f"{r['step_height']:.1f} | {r['c_o']:.2f} | {r['tower_radius']:.1f} | {r['table1']} | {r['case1_towers']} | "
                    + " | ".join(f"{r[c]:.3g}" for c in cells) + " |\n")
        most = max(rows, key=lambda r: (r["claims_held"], -r["distance"]))
        f.write(f"\nMost claims held together: {most['claims_held']} of 8 (trial {most['trial']}, distance "
                f"{most['distance']:.3f}); held by no trial: "
                + ", ".join(k[6:] for k in rows[0] if k.startswith("claim.") and not any(r[k] for r in rows)) + "\n")

    best = ranked[0]
    for case in CASES:
        scenario = wingflock.load_scenario(ROOT / "scenarios" / "paper" / f"{case}.yaml", overrides_of(best, case))
        (out / f"{case}.yaml").write_text(
            f"# The best fit of studies/paper_fit.py (trial {best['trial']}, distance {best['distance']:.4f}):\n"
            f"# eq16_rate_term {best['eq16_rate_term']}, Table 2 read {best['table2']}, case-1 steps "
            f"{best['step_height']:.1f} m, c_o {best['c_o']:.3f}, towers r = {best['tower_radius']:.2f} m, "
            f"Table 1 {best['table1']}, case-1 towers {best['case1_towers']}\n"
            + scenario.to_yaml())
    print(f"best: trial {best['trial']}, distance {best['distance']:.4f}, claims {best['claims_held']}/8 -> {out}")


if __name__ == "__main__":
    main()
