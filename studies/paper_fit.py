#!/usr/bin/python3
"""Fit the paper's unstated details to its Table 3 (docs/reproduction.md, "What the paper's setup
would have to be").

Each Optuna trial picks a candidate setup from the search space (--space, a YAML file; the
shipped one is studies/paper-fit-space.yaml), runs both paper cases under both methods over
--seeds seeds through the Python package, and scores the 16 cells of Table 3 against the paper:

    distance = mean over the 16 cells of log(ours / paper)^2,

with Lambda taken as its complement, the share of time disconnected, floored at 0.5 %
(log((1 - Lambda + 0.005) / (1 - Lambda_paper + 0.005))): Lambda is near 1 in both, and what
the paper reports is how often the network breaks. The factors (FACTORS below) are the paper's
ambiguous readings (eq. 16's rate term, Tables 1 and 2), case 1's altitude steps and towers,
the improved APF's gain and the links. A factor the space leaves out stays at its first
trial's value, the project's default.

The sampler (TPE) has a fixed seed, so the search is reproducible. Writes into --out: trials.csv
(every trial: factors, distance, claims held, the 16 means), best.md (the best candidates beside
the paper, with the paper's claims for each) and sensitivity.csv (each cell against each factor
over the trials); and into --scenarios, case1.yaml and case2.yaml: the canonical scenarios with
the best candidate's values, rounded, on their lines and commented. The defaults rewrite the
shipped results:

    studies/paper_fit.py --trials 120 --seeds 20
"""
import argparse
import csv
import difflib
import math
import re
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

import wingflock

ROOT = Path(__file__).resolve().parents[1]
PAPER = {(c["case"], c["method"]): c for c in wingflock.paper_table3()}
METRICS = ["kappa_bar", "e_q_bar", "e_h_bar", "Lambda"]
CASES = ["case1", "case2"]
METHODS = ["normal", "proposed"]
TABLE2 = {"as-read": (2.0, 1.0), "symbol-list": (1.0, 2.0)}  # (c_ql, c_pl)
TABLE1 = {"as-printed": (0.3, 1.0), "swapped": (1.0, 0.3)}  # (tau_hd, tau_h) [s]
DT = 0.025  # the paper's step [s]


@dataclass(frozen=True)
class Factor:
    """A detail the fit may vary: its value in the first trial (the project's), and what it admits:
    the readings of a categorical factor, or the interval a numeric one's range must lie in."""
    default: object
    readings: tuple = ()
    admits: tuple = (-math.inf, math.inf)
    meaning: str = ""


FACTORS = {
    "eq16_rate_term": Factor("exact", ("exact", "one", "none"), meaning="eq. 16's tau_i, never defined"),
    "table1": Factor("as-printed", tuple(TABLE1), meaning="Table 1's [tau_hdot, tau_h]"),
    "table2": Factor("as-read", tuple(TABLE2), meaning="Table 2's (c_ql, c_pl)"),
    "step_height": Factor(20.0, admits=(0.0, 80.0), meaning="case 1's altitude steps [m]"),
    "step_shift": Factor(0.0, admits=(-20.0, 14.0), meaning="the shift of case 1's step times from 25, 40, 65 s [s]"),
    "case1_towers_x": Factor(200.0, admits=(40.0, 260.0), meaning="case 1's towers' x [m]"),
    "case1_towers_y": Factor(30.0, admits=(0.0, 75.0), meaning="their offset from the first leg [m]"),
    "tower_radius": Factor(8.0, admits=(0.5, 30.0), meaning="case 1's towers' radius [m]"),
    "c_o": Factor(1.0, admits=(1e-3, 1e3), meaning="the improved APF's gain [1/s^2]"),
    "eta": Factor(100.0, admits=(1.0, 1e4), meaning="the obstacles' potential scale eta [m^4/s^2]"),
    "rho0": Factor(20.0, admits=(5.0, 50.0), meaning="the obstacles' detection range rho_0 [m]"),
    "comms_period": Factor(0.0, admits=(0.0, 2.0), meaning="seconds between broadcasts"),
    "comms_delay": Factor(0.0, admits=(0.0, 1.0), meaning="latency of every message [s]"),
}


class SpaceError(Exception):
    """A search space file's mistake, located: file:line:col: key: what."""


def load_space(path):
    """The search space of a YAML file: factor -> ("choices", [..]) or ("range", low, high, log).
    Raises SpaceError naming the file, line, column and key of a mistake."""
    text = Path(path).read_text()
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as e:
        raise SpaceError(f"{path}: {e}") from None

    def fail(node, key, what):
        raise SpaceError(f"{path}:{node.start_mark.line + 1}:{node.start_mark.column + 1}: {key}: {what}")

    if root is None or not isinstance(root, yaml.MappingNode):
        raise SpaceError(f"{path}: not a map of factors (expected `factor: {{choices: [...]}}` lines)")
    space = {}
    for key_node, spec in root.value:
        name = key_node.value
        if name not in FACTORS:
            close = difflib.get_close_matches(name, FACTORS, n=1)
            fail(key_node, name, f"not a factor of the fit (expected one of {', '.join(FACTORS)})"
                 + (f"; did you mean `{close[0]}`?" if close else ""))
        if name in space:
            fail(key_node, name, "given twice")
        factor = FACTORS[name]
        if not isinstance(spec, yaml.MappingNode):
            fail(spec, name, "not a map (expected {choices: [...]} or {low: L, high: H})")
        fields = {k.value: (k, v) for k, v in spec.value}
        known = ["choices"] if "choices" in fields else ["low", "high", "log"]
        for k, (k_node, _) in fields.items():
            if k not in known:
                fail(k_node, f"{name}.{k}", f"unknown key (expected {' or '.join(known)})")
        if factor.readings and "choices" not in fields:
            fail(spec, name, f"a choice of readings, not a range (expected choices among {', '.join(factor.readings)})")
        if "choices" in fields:
            node = fields["choices"][1]
            if not isinstance(node, yaml.SequenceNode) or not node.value:
                fail(node, f"{name}.choices", "empty (expected a list of at least one choice)")
            choices = []
            for item in node.value:
                choices.append(reading_of(name, factor, item, lambda what, item=item: fail(item, f"{name}.choices", what)))
            space[name] = ("choices", choices)
            continue
        for k in ("low", "high"):
            if k not in fields:
                fail(spec, name, f"missing `{k}` (expected {{low: L, high: H}} or {{choices: [...]}})")
        low, high = (number_of(fields[k][1], lambda what, k=k: fail(fields[k][1], f"{name}.{k}", what))
                     for k in ("low", "high"))
        log = False
        if "log" in fields:
            node = fields["log"][1]
            if node.value not in ("true", "false"):
                fail(node, f"{name}.log", f"`{node.value}` is not a boolean (expected true or false)")
            log = node.value == "true"
        if not low < high:
            fail(spec, name, f"the range [{low:g}, {high:g}] is empty (expected low < high)")
        lo, hi = factor.admits
        if not (lo <= low and high <= hi):
            fail(spec, name, f"[{low:g}, {high:g}] leaves [{lo:g}, {hi:g}], what the fit admits for {factor.meaning}")
        if log and low <= 0:
            fail(spec, name, f"a log scale needs low > 0 (it is {low:g})")
        space[name] = ("range", low, high, log)
    return space


def number_of(node, fail):
    if not isinstance(node, yaml.ScalarNode) or node.style is not None:
        fail(f"`{getattr(node, 'value', node)}` is not a number")
    try:
        value = float(node.value)
    except ValueError:
        fail(f"`{node.value}` is not a number")
    if not math.isfinite(value):
        fail(f"`{node.value}` is not finite")
    return value


def reading_of(name, factor, node, fail):
    """One choice of a factor: a reading's name, or a number within what the factor admits."""
    if factor.readings:
        if not isinstance(node, yaml.ScalarNode) or node.value not in factor.readings:
            value = getattr(node, "value", "")
            close = difflib.get_close_matches(str(value), factor.readings, n=1)
            fail(f"`{value}` is not a reading of {factor.meaning} (expected one of {', '.join(factor.readings)})"
                 + (f"; did you mean `{close[0]}`?" if close else ""))
        return node.value
    value = number_of(node, fail)
    lo, hi = factor.admits
    if not lo <= value <= hi:
        fail(f"{value:g} is outside [{lo:g}, {hi:g}], what the fit admits for {factor.meaning}")
    return value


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
        "control.potential.eta": params["eta"],
        "control.potential.rho0": params["rho0"],
    }
    if params["comms_period"] > 0 or params["comms_delay"] > 0:
        o["comms.period"] = params["comms_period"]
        o["comms.delay"] = params["comms_delay"]
    if case == "case1":
        h, dt = params["step_height"], params["step_shift"]
        o["leader.altitude_steps"] = [{"t": 25 + dt, "h": 100 + h}, {"t": 40 + dt, "h": 100},
                                      {"t": 65 + dt, "h": 100 - h}]
        for k, sign in ((0, 1.0), (1, -1.0)):
            o[f"obstacles.{k}.radius"] = params["tower_radius"]
            o[f"obstacles.{k}.axis"] = [params["case1_towers_x"], sign * params["case1_towers_y"]]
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


def rounded(params):
    """The candidate as the shipped scenarios write it: numbers to three significant digits, the
    latency to the whole steps a run rounds it up to anyway."""
    out = dict(params)
    for name, value in params.items():
        if isinstance(value, float):
            out[name] = float(f"{value:.3g}")
    out["comms_delay"] = math.ceil(params["comms_delay"] / DT - 1e-9) * DT
    return out


def number(v):
    return f"{v:g}"


def fitted_lines(params, case, searched):
    """What the fit sets in the canonical file of `case`, for the factors it searched: the value
    and the comment of each line, by the key's path (list items by index)."""
    c_ql, c_pl = TABLE2[params["table2"]]
    tau_hd, tau_h = TABLE1[params["table1"]]
    edits = {}
    if "eq16_rate_term" in searched:
        edits["vehicle.eq16_rate_term"] = (params["eq16_rate_term"],
                                           "fitted: eq. 16's tau_i is undefined (docs/model.md §2)")
    if "table1" in searched:
        edits["vehicle.tau_hd"] = (number(tau_hd), f"fitted: Table 1's pair {params['table1']}")
        edits["vehicle.tau_h"] = (number(tau_h), f"fitted: Table 1's pair {params['table1']}")
    if "table2" in searched:
        edits["control.altitude_consensus.c_ql"] = (number(c_ql), f"fitted: Table 2 {params['table2']} (docs/model.md §3)")
        edits["control.altitude_consensus.c_pl"] = (number(c_pl), f"fitted: Table 2 {params['table2']} (docs/model.md §3)")
    if "c_o" in searched:
        edits["control.lm_apf.c_o"] = (number(params["c_o"]), "fitted: the paper gives no value (docs/model.md §4)")
    if "eta" in searched:
        edits["control.potential.eta"] = (number(params["eta"]), "fitted, against Table 2's 100")
    if "rho0" in searched:
        edits["control.potential.rho0"] = (number(params["rho0"]), "fitted, against Table 2's 20")
    if case == "case1" and searched & {"step_height", "step_shift"}:
        h, dt = params["step_height"], params["step_shift"]
        steps = [(25 + dt, 100 + h), (40 + dt, 100), (65 + dt, 100 - h)]
        for k, (t, height) in enumerate(steps):
            edits[f"leader.altitude_steps.{k}"] = (
                f"{{t: {number(t)}, h: {number(height)}}}",
                "fitted: the steps' size and times, drawn in the paper's figure, not given" if k == 0
                else "fitted: as the first step")
    if case == "case1" and searched & {"case1_towers_x", "case1_towers_y", "tower_radius"}:
        for k, sign, comment in ((0, 1, "fitted: the paper gives no obstacles; its captions place the encounter "
                                          "at t = 25 s"), (1, -1, "fitted: as the first")):
            edits[f"obstacles.{k}"] = (
                f"{{type: cylinder, axis: [{number(params['case1_towers_x'])}, {number(sign * params['case1_towers_y'])}], "
                f"radius: {number(params['tower_radius'])}}}", comment)
    return edits


def with_comment(old, text, comment):
    """text with its comment where the old line had its own (or two spaces after it)."""
    column = old.find("#") if "#" in old else 0
    return f"{text:<{max(column, len(text) + 2)}}# {comment}"


def edited(text, edits):
    """The canonical file's text with the lines at the edits' paths replaced (indentation gives
    a line's path; a list's `- ` items are indexed); every edit must find its line."""
    out, stack, done = [], [], set()
    for line in text.split("\n"):
        m = re.match(r"^(\s*)(- )?([A-Za-z_0-9]+:)?(.*)$", line)
        indent, item, key = len(m.group(1)), m.group(2), m.group(3)
        if line.strip() and not line.lstrip().startswith("#"):
            while stack and stack[-1][0] >= indent and not (item and stack[-1][2]):
                stack.pop()
            if item:
                parent = stack[-1]
                index = parent[3] = parent[3] + 1
                path = ".".join([s[1] for s in stack] + [str(index)])
                if path in edits:
                    line = with_comment(line, f"{' ' * indent}- {edits[path][0]}", edits[path][1])
                    done.add(path)
            elif key:
                path = ".".join([s[1] for s in stack] + [key[:-1]])
                rest = m.group(4).split("#")[0].strip()
                if path in edits:
                    line = with_comment(line, f"{' ' * indent}{key} {edits[path][0]}", edits[path][1])
                    done.add(path)
                stack.append([indent, key[:-1], not rest, -1])
        out.append(line)
    missing = set(edits) - done
    if missing:
        raise RuntimeError(f"the canonical scenario has no line for {', '.join(sorted(missing))}")
    return "\n".join(out)


def ship(params, searched, trial, distance, held, folder):
    """scenarios/paper-fit/caseN.yaml: the canonical file with the fitted values."""
    folder.mkdir(parents=True, exist_ok=True)
    for case in CASES:
        canonical = ROOT / "scenarios" / "paper" / f"{case}.yaml"
        text = edited(canonical.read_text(), fitted_lines(params, case, searched))
        text = re.sub(r'^description: .*$', f'description: "{case[:-1].capitalize()} {case[-1]} fitted to Table 3 '
                      f'by studies/paper_fit.py"', text, count=1, flags=re.M)
        if params["comms_period"] > 0 or params["comms_delay"] > 0:
            text = text.rstrip("\n") + (
                "\n\ncomms:               # fitted: links as a real system runs them; the paper does not say\n"
                f"  period: {number(params['comms_period'])}        # seconds between broadcasts\n"
                f"  delay: {number(params['comms_delay'])}        # latency of every message [s]\n")
        header = (f"# Paper {case[:-1]} {case[-1]} with the unstated details that fit Table 3 best: "
                  f"studies/paper_fit.py, trial {trial},\n# distance {distance:.3f}, {sum(held.values())} of the "
                  "paper's 8 claims (docs/reproduction.md, \"What the paper's\n# setup would have to be\"). Every "
                  "other key is the canonical scenarios/paper/'s;\n# the fitted ones say so.\n")
        target = folder / f"{case}.yaml"
        target.write_text(header + re.sub(r"\A(#.*\n)+", "", text))
        # The file must be the candidate: the same scenario as the canonical one with its overrides.
        shipped = wingflock.load_scenario(target).to_yaml()
        expected = wingflock.load_scenario(canonical, overrides_of(params, case)).to_yaml()
        strip = lambda y: re.sub(r"^description: .*$", "", y, flags=re.M)
        if strip(shipped) != strip(expected):
            raise RuntimeError(f"{target} is not the fitted candidate")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=120)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--sampler-seed", type=int, default=1)
    parser.add_argument("--space", default=str(ROOT / "studies" / "paper-fit-space.yaml"),
                        help="the search space (default: studies/paper-fit-space.yaml)")
    parser.add_argument("--duration", type=float, help="seconds of flight (default: the paper's; shorter only to try the script)")
    parser.add_argument("--out", default=str(ROOT / "studies" / "results" / "paper-fit"),
                        help="trials.csv, best.md, sensitivity.csv (default: studies/results/paper-fit)")
    parser.add_argument("--scenarios", default=str(ROOT / "scenarios" / "paper-fit"),
                        help="where the best candidate's case1.yaml and case2.yaml go (default: scenarios/paper-fit)")
    args = parser.parse_args()
    try:
        space = load_space(args.space)
    except (SpaceError, OSError) as e:
        sys.exit(f"paper_fit: error: {e}")

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(1, args.seeds + 1))
    rows = []

    def objective(trial):
        params = {}
        for name, factor in FACTORS.items():
            spec = space.get(name)
            if spec is None:
                params[name] = factor.default
            elif spec[0] == "choices":
                params[name] = trial.suggest_categorical(name, spec[1])
            else:
                params[name] = trial.suggest_float(name, spec[1], spec[2], log=spec[3])
        means, distance, held = evaluate(params, seeds, args.duration)
        rows.append({"trial": trial.number, **params, "distance": distance, "claims_held": sum(held.values()),
                     **{f"claim.{k}": int(v) for k, v in held.items()},
                     **{f"{c}.{m}.{x}": v for (c, m), cell in means.items() for x, v in cell.items()}})
        print(f"trial {trial.number}: distance {distance:.4f}, claims {sum(held.values())}/8, {params}", flush=True)
        return distance

    # The project's reading (the defaults) is the first trial, so the search starts from it; a
    # default outside the space's range starts from the range's nearest end.
    first = {}
    for name, spec in space.items():
        default = FACTORS[name].default
        first[name] = (default if default in spec[1] else spec[1][0]) if spec[0] == "choices" \
            else min(max(default, spec[1]), spec[2])
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=args.sampler_seed))
    study.enqueue_trial(first)
    study.optimize(objective, n_trials=args.trials)

    with open(out / "trials.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)

    factors = list(space)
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
    show = lambda v: f"{v:.3g}" if isinstance(v, float) else str(v)
    with open(out / "best.md", "w") as f:
        f.write(f"# The paper's Table 3 against candidate setups ({len(rows)} trials, {args.seeds} seeds each)\n\n")
        f.write("distance: mean squared log-ratio over the 16 cells (docs/reproduction.md)\n\n")
        f.write("| | distance | claims held | " + " | ".join(FACTORS) + " | "
                + " | ".join(f"{c} {m} {x}" for c in CASES for m in METHODS for x in METRICS) + " |\n")
        f.write("|---" * (3 + len(FACTORS) + len(cells)) + "|\n")
        f.write("| paper | 0 | 8 | " + " | " * (len(FACTORS) - 1) + " | "
                + " | ".join(f"{PAPER[(c, m)][x]:.3g}" for c in CASES for m in METHODS for x in METRICS) + " |\n")
        for label, r in [("default", default)] + [(f"best {k + 1}", r) for k, r in enumerate(ranked[:5])]:
            f.write(f"| {label} | {r['distance']:.3f} | {r['claims_held']} | "
                    + " | ".join(show(r[name]) for name in FACTORS) + " | "
                    + " | ".join(f"{r[c]:.3g}" for c in cells) + " |\n")
        most = max(rows, key=lambda r: (r["claims_held"], -r["distance"]))
        f.write(f"\nMost claims held together: {most['claims_held']} of 8 (trial {most['trial']}, distance "
                f"{most['distance']:.3f}); held by no trial: "
                + (", ".join(k[6:] for k in rows[0] if k.startswith("claim.") and not any(r[k] for r in rows))
                   or "none") + "\n")

    best = ranked[0]
    ship(rounded({name: best[name] for name in FACTORS}), set(space), best["trial"], best["distance"],
         {k: best[k] for k in best if k.startswith("claim.")}, Path(args.scenarios))
    print(f"best: trial {best['trial']}, distance {best['distance']:.4f}, claims {best['claims_held']}/8 -> "
          f"{out}, {args.scenarios}")


if __name__ == "__main__":
    main()
