"""wingflock from Python: scenarios, whole runs, step-by-step simulation and your own
flocking law, over the same C++ core as the ``wingflock`` program (docs/python.md).

    import wingflock
    result = wingflock.run("scenarios/paper/case1.yaml", method="proposed", seed=3)
    result.metrics["kappa_bar"], result.series["e_q"], result.states["h"]
"""

import json
import os
from pathlib import Path

import numpy as np

from . import _core
from ._errors import ControllerError, NumericalError, ScenarioError

__all__ = [
    "ControllerError",
    "NumericalError",
    "Result",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "State",
    "laws",
    "load_run",
    "load_scenario",
    "paper_table3",
    "run",
    "run_many",
]

__version__ = "0.1.0"

State = _core.State
State.__doc__ = """A swarm's state between two steps (Simulation.state()): what decides the rest of
the run, and nothing else. Simulation.set_state() goes on from it bit for bit."""


# ---------------------------------------------------------------------------------------------
# Scenarios


def _yaml_value(value):
    """An override's value as YAML text: words as they are, anything else as JSON (which YAML
    reads)."""
    if isinstance(value, str):
        return value
    if isinstance(value, np.generic):
        value = value.item()
    return json.dumps(value.tolist() if isinstance(value, np.ndarray) else value)


def _overrides(items):
    """(path, value, flag) triples from `key.path=value` strings, {path: value} dicts and
    (path, value) pairs, in order."""
    if isinstance(items, (str, dict)):
        items = [items]
    out = []
    for item in items or ():
        if isinstance(item, str):
            out.append((*_core.parse_override(item), ""))
        elif isinstance(item, dict):
            out.extend((str(k), _yaml_value(v), "") for k, v in item.items())
        else:
            path, value = item
            out.append((str(path), _yaml_value(value), ""))
    return out


class Scenario:
    """Everything fixed for a run: the vehicle, the laws and their gains, the leader, the
    obstacles, the outputs (docs/scenario-format.md lists every key). Immutable: overrides give
    a new scenario."""

    __slots__ = ("_core",)

    def __init__(self, core):
        if not isinstance(core, _core.Scenario):
            raise TypeError("use wingflock.load_scenario(path) or Scenario.from_dict(d)")
        self._core = core

    @classmethod
    def from_dict(cls, d, overrides=None):
        """A scenario from a dict shaped as a scenario file (to_dict's form). Keys left out
        take their defaults; errors name the key path (``source`` is ``"dict"``)."""
        import yaml

        text = yaml.safe_dump(d, sort_keys=False)
        try:
            return cls(_core.load_scenario_text(text, "dict", _overrides(overrides)))
        except ScenarioError as e:
            if e.source != "dict":
                raise
            # The lines and columns are those of the dict's YAML form: not the user's.
            message = f"dict: {e.key}: {e.problem}" if e.key else f"dict: {e.problem}"
            raise ScenarioError(message, "dict", 0, 0, e.key, e.problem) from None

    def to_dict(self):
        """Every key with its resolved value, as the run folder's scenario.yaml holds them."""
        import yaml

        return yaml.safe_load(self.to_yaml())

    def to_yaml(self):
        """The resolved scenario as YAML: every key, defaults filled in; loading it gives back
        the same scenario bit for bit."""
        return self._core.to_yaml()

    def with_overrides(self, *overrides, **keys):
        """A copy with keys replaced before validation, as ``--set`` does: strings
        ``"key.path=value"``, dicts ``{"key.path": value}``, or keywords for top-level-free
        paths with ``__`` for the dots (``control__r=30``)."""
        items = list(overrides) + [{k.replace("__", "."): v} for k, v in keys.items()]
        return Scenario(_core.load_scenario_text(self.to_yaml(), self.name, _overrides(items)))

    name = property(lambda self: self._core.name, doc="the scenario's name")
    n_uav = property(lambda self: self._core.n_uav, doc="swarm size")
    seed = property(lambda self: self._core.seed, doc="seed of the initial draw")
    dt = property(lambda self: self._core.dt, doc="control and integration step [s]")
    steps = property(lambda self: self._core.steps, doc="steps of a whole run")
    variant = property(lambda self: self._core.variant,
                       doc="the flocking and avoidance pairing's name: normal, proposed or "
                           "<flocking>+<avoidance>")

    def __repr__(self):
        return f"<wingflock.Scenario {self.name!r}: {self.n_uav} UAVs, {self.variant}, seed {self.seed}>"

    def __reduce__(self):
        return (Scenario._from_yaml, (self.to_yaml(),))

    @staticmethod
    def _from_yaml(text):
        return Scenario(_core.load_scenario_text(text, "scenario", []))


def load_scenario(path, overrides=None):
    """Loads a scenario file strictly (unknown keys, ranges, did-you-mean), with overrides
    applied before validation (see Scenario.with_overrides). Raises ScenarioError."""
    return Scenario(_core.load_scenario_file(os.fspath(path), _overrides(overrides)))


def paper_table3():
    """The paper's Table 3: a dict per case and method (case, method, kappa_bar, e_q_bar [m],
    e_h_bar [m], Lambda as a fraction)."""
    return _core.paper_table3()


def laws():
    """Every law a scenario can pick, as ``wingflock laws`` lists them: dicts with name, kind
    ("flocking" or "avoidance"), summary and parameters (key, expected, default, unit, doc)."""
    return _core.laws()


# ---------------------------------------------------------------------------------------------
# Runs


def _resolve(scenario, method=None, flocking=None, avoidance=None, seed=None, states_every=None,
             overrides=None):
    """The scenario with a run's choices applied as the command line applies its flags: the
    method's pairing, the flocking and avoidance laws, the seed, then the overrides. Returns
    (scenario, controller, its name)."""
    items = []
    if method is not None:
        items += [(p, v, f"method={method}") for p, v in _core.method_overrides(method)]
    law = None
    if callable(flocking):
        law = flocking
    elif flocking is not None:
        items.append(("control.flocking", str(flocking), f"flocking={flocking}"))
    if avoidance is not None:
        items.append(("control.avoidance", str(avoidance), f"avoidance={avoidance}"))
    if seed is not None:
        items.append(("simulation.seed", _yaml_value(seed), f"seed={seed}"))
    if states_every is not None:
        items.append(("output.states_every", _yaml_value(states_every), f"states_every={states_every}"))
    items += _overrides(overrides)
    if isinstance(scenario, Scenario):
        core = (_core.load_scenario_text(scenario.to_yaml(), scenario.name, items)
                if items else scenario._core)
    else:
        core = _core.load_scenario_file(os.fspath(scenario), items)
    name = getattr(law, "__name__", type(law).__name__) if law is not None else ""
    return core, law, name


class Result:
    """A whole run: summary.json's content, the metrics of every step and the recorded
    states, as numpy arrays.

    summary
        summary.json's dict (schema, scenario, variant, seed, metrics, ...).
    metrics
        summary["metrics"]: kappa_bar, e_q_bar, e_h_bar, Lambda, ... (docs/cli.md).
    series
        timeseries.csv's columns: name -> array (steps,).
    states
        states.csv's quantities as arrays (snapshots, n_uav), UAV order: x, y, h [m], V [m/s],
        psi [rad], hdot [m/s], the commands V_c, psi_c, h_c and the damping nu; ``t``
        (snapshots,). Every output.states_every-th step and the last. A UAV lost (failures) is
        NaN from the snapshot it is gone.
    warnings
        (kind, message) pairs: what may defeat the run's purpose (docs/cli.md).
    """

    def __init__(self, summary, series, states, warnings=(), scenario=None):
        self.summary = summary
        self.series = series
        self.states = states
        self.warnings = list(warnings)
        self.scenario = scenario

    @property
    def metrics(self):
        return self.summary["metrics"]

    def to_pandas(self):
        """The series as a pandas DataFrame indexed by t."""
        import pandas as pd

        return pd.DataFrame(self.series).set_index("t")

    def states_to_pandas(self):
        """The states as a long pandas DataFrame, a row per snapshot and UAV (states.csv's
        form)."""
        import pandas as pd

        t = self.states["t"]
        n = self.states["x"].shape[1] if self.states["x"].ndim == 2 else 0
        columns = {"t": np.repeat(t, n), "uav": np.tile(np.arange(n), len(t))}
        for name, values in self.states.items():
            if name != "t":
                columns[name] = values.reshape(-1)
        return pd.DataFrame(columns)

    def __repr__(self):
        m = self.metrics
        return (f"<wingflock.Result {self.summary.get('variant')} seed {self.summary.get('seed')}: "
                f"kappa_bar {m['kappa_bar']:.4g}, e_q_bar {m['e_q_bar']:.4g} m, "
                f"e_h_bar {m['e_h_bar']:.4g} m, Lambda {m['Lambda']:.4g}>")


def _result(raw, scenario):
    return Result(json.loads(raw["summary"]), raw["series"], raw["states"], raw["warnings"],
                  Scenario(scenario))


def run(scenario, *, method=None, flocking=None, avoidance=None, seed=None, states_every=None,
        overrides=None):
    """Runs a scenario (a Scenario or a file's path) from its initial draw to the end.

    method: "normal" or "proposed" (the paper's pairings); flocking: a law's name, or a
    controller, a callable ``f(swarm) -> (n_uav, 3) array`` (docs/python.md); avoidance: an
    avoidance law's name; seed: the initial draw's; states_every: keep every k-th snapshot
    (0: none); overrides: as Scenario.with_overrides. The same numbers as ``wingflock run``
    with the same choices. Raises ScenarioError, NumericalError or ControllerError.
    """
    core, law, name = _resolve(scenario, method, flocking, avoidance, seed, states_every, overrides)
    return _result(_core.run(core, law, name), core)


def run_many(runs, *, threads=0, **common):
    """Runs a batch on `threads` threads (0: every core) with the GIL released, and returns
    the results in the order given: the same for any number of threads.

    runs: an iterable of dicts of run()'s keywords (with "scenario"), or of seeds, each then
    run with `common` (which holds "scenario"). A Python controller runs on the workers too,
    taking the GIL for its calls.
    """
    jobs = []
    for item in runs:
        spec = dict(common)
        spec.update(item if isinstance(item, dict) else {"seed": item})
        if "scenario" not in spec:
            raise TypeError("run_many: each run needs a scenario (in the run or as a keyword)")
        jobs.append(_resolve(spec.pop("scenario"), **spec))
    cores = [j[0] for j in jobs]
    raws = _core.run_many(cores, [j[1] for j in jobs], [j[2] for j in jobs], int(threads))
    return [_result(raw, core) for raw, core in zip(raws, cores)]


def load_run(folder):
    """Reads a run folder that ``wingflock run`` wrote into a Result (the same arrays as
    run() gives for that run)."""
    folder = Path(folder)
    summary_path = folder / "summary.json"
    if not summary_path.is_file():
        raise FileNotFoundError(f"{folder}: not a finished run folder (no summary.json)")
    summary = json.loads(summary_path.read_text())
    series = _read_csv(folder / "timeseries.csv")
    states = {"t": np.empty(0)}
    states_path = folder / "states.csv"
    if states_path.is_file():
        table = _read_csv(states_path)
        n = int(table["uav"].max()) + 1 if len(table["uav"]) else 0
        snapshots = len(table["t"]) // n if n else 0
        states = {"t": table["t"][::n] if n else np.empty(0)}
        for name, values in table.items():
            if name not in ("t", "uav"):
                states[name] = values.reshape(snapshots, n)
    scenario = None
    if (folder / "scenario.yaml").is_file():
        scenario = load_scenario(folder / "scenario.yaml")
    return Result(summary, series, states, [tuple(w.values()) for w in summary.get("warnings", [])],
                  scenario)


def _read_csv(path):
    """A numeric CSV file with a header as name -> float array (shortest round-trip numbers
    read back exactly)."""
    with open(path) as f:
        names = f.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",", ndmin=2) if path.stat().st_size else np.empty((0, len(names)))
    if data.size == 0:
        data = data.reshape(0, len(names))
    return {name: data[:, k].copy() for k, name in enumerate(names)}


# ---------------------------------------------------------------------------------------------
# Step by step


class Simulation:
    """A swarm stepped from Python.

        sim = wingflock.Simulation("scenarios/paper/case1.yaml", seed=1)
        sim.step(40)
        sim.t, sim.positions, sim.graph(), sim.metrics()

    The arrays (positions, velocities, headings, airspeeds, climb_rates, commands) are
    read-only views, in UAV order, of buffers that stay at the same address for the life of
    the simulation and show the current step; copy them to keep a step's values.
    """

    def __init__(self, scenario, *, seed=None, method=None, flocking=None, avoidance=None,
                 overrides=None):
        core, law, name = _resolve(scenario, method, flocking, avoidance, None, None, overrides)
        self._sim = _core.Simulation(core, core.seed if seed is None else int(seed), law, name)

    def step(self, n=1):
        """Takes n steps of dt; returns the simulation."""
        self._sim.step(n)
        return self

    scenario = property(lambda self: Scenario(self._sim.scenario), doc="the scenario it runs")
    t = property(lambda self: self._sim.t, doc="time of the current snapshot [s]")
    step_index = property(lambda self: self._sim.step_index, doc="index k of the current snapshot")
    n_uav = property(lambda self: self._sim.n_uav,
                     doc="UAVs flying: the swarm's size less those lost (failures), whose rows "
                         "leave the views below (the others stay in id order)")
    positions = property(lambda self: self._sim.positions, doc="(n_uav, 3) [x, y, h] [m]")
    velocities = property(lambda self: self._sim.velocities,
                          doc="(n_uav, 3) [V cos psi, V sin psi, hdot] [m/s]")
    headings = property(lambda self: self._sim.headings, doc="(n_uav,) psi [rad]")
    airspeeds = property(lambda self: self._sim.airspeeds, doc="(n_uav,) V [m/s]")
    climb_rates = property(lambda self: self._sim.climb_rates, doc="(n_uav,) hdot [m/s]")
    commands = property(lambda self: self._sim.commands,
                        doc="(n_uav, 3) the autopilot commands [V_c, psi_c, h_c] the next step "
                            "holds [m/s, rad, m]")

    @property
    def leader(self):
        """The leader at the current time: (position [x, y, h] [m], velocity [m/s])."""
        return self._sim.leader

    def graph(self):
        """The neighbour graph of the current snapshot (UAVs within control.r) as CSR arrays
        (indptr (n_uav + 1,), indices): the neighbours of UAV i are
        indices[indptr[i]:indptr[i + 1]], ascending. Fresh arrays at each call."""
        return self._sim.graph()

    def adjacency(self):
        """The neighbour graph as a scipy.sparse CSR matrix of ones."""
        from scipy.sparse import csr_matrix

        indptr, indices = self.graph()
        return csr_matrix((np.ones(len(indices)), indices, indptr), shape=(self.n_uav, self.n_uav))

    def metrics(self):
        """The metrics of the last step taken, timeseries.csv's columns as a dict; None
        before the first step."""
        return self._sim.metrics()

    def state(self):
        """A copy of the state (State): set_state() goes on from it bit for bit."""
        return self._sim.state()

    def set_state(self, state):
        """Goes on from a state this simulation's state() gave."""
        self._sim.set_state(state)

    def __repr__(self):
        return f"<wingflock.Simulation {self._sim.scenario.name!r}: {self.n_uav} UAVs at t = {self.t} s>"
