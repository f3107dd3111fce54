"""Your own flocking law in Python: a vectorised function of the swarm's arrays, flown on the
fixed-wing model with its autopilot limits, beside the paper's method.

The law here is a simple one: align with the neighbours' mean velocity, keep spacing with a
linear spring to the desired distance d, and track the leader.

    python3 examples/python/custom_controller.py --seeds 5
"""
import argparse
from pathlib import Path

import numpy as np

import wingflock

ROOT = Path(__file__).resolve().parents[2]


def spring_flocking(d=20.0, k_spring=0.05, k_align=0.8, k_q=0.4, k_p=1.0):
    """A law: given the swarm (a dict of arrays, docs/python.md), every UAV's acceleration."""

    def spring_flocking(swarm):
        q, p = swarm["positions"], swarm["velocities"]
        indptr, indices = swarm["indptr"], swarm["indices"]
        n = len(q)
        degree = np.diff(indptr)
        rows = np.repeat(np.arange(n), degree)
        delta = q[indices] - q[rows]                         # from i to its neighbour j
        distance = np.linalg.norm(delta, axis=1, keepdims=True)
        pull = k_spring * (distance - d) * delta / np.maximum(distance, 1e-9)
        spring = np.zeros((n, 3))
        np.add.at(spring, rows, pull)
        mean_p = np.zeros((n, 3))
        np.add.at(mean_p, rows, p[indices])
        align = np.where(degree[:, None] > 0, mean_p / np.maximum(degree, 1)[:, None] - p, 0.0)
        leader = -k_q * (q - swarm["leader_position"]) - k_p * (p - swarm["leader_velocity"])
        return spring + k_align * align + leader

    return spring_flocking


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--duration", type=float, help="seconds of flight (default: the paper's)")
    args = parser.parse_args()
    overrides = {"simulation.duration": args.duration} if args.duration else None
    scenario = wingflock.load_scenario(ROOT / "scenarios" / "paper" / "case1.yaml", overrides)
    seeds = range(1, args.seeds + 1)
    mine = wingflock.run_many(seeds, scenario=scenario, flocking=spring_flocking(), avoidance="lm-apf")
    paper = wingflock.run_many(seeds, scenario=scenario, method="proposed")
    for runs in (mine, paper):
        name = runs[0].summary["variant"]  # the controller's name + the avoidance law
        m = {k: np.mean([r.metrics[k] for r in runs]) for k in ("kappa_bar", "e_q_bar", "e_h_bar", "Lambda")}
        print(f"{name:24s} kappa_bar {m['kappa_bar']:.4f}  e_q_bar {m['e_q_bar']:.3f} m  "
              f"e_h_bar {m['e_h_bar']:.3f} m  Lambda {m['Lambda']:.3f}")


if __name__ == "__main__":
    main()
