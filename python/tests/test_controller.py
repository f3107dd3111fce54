"""Your own flocking law in Python: called once a step with the swarm's arrays."""
import numpy as np
import pytest

import wingflock
from conftest import PAPER


def normal_flocking(scenario):
    """The paper's normal 3D flocking without its obstacle term (docs/model.md, eq. 9 and 13),
    written from the equations:

        u_i = -c1 sum_j (p_i - p_j) - c2 sum_j grad U_f(||q_i - q_j||) - c4 (p_i - p_L) - c5 (q_i - q_L)
        U_f(s) = d^2 / s^2 + ln s^2,  grad U_f = U_f'(s) (q_i - q_j) / s,  U_f'(s) = 2 / s - 2 d^2 / s^3

    with U_f' taken at s_min below s_min (the singularity guard) and zero at s = 0."""
    control = scenario.to_dict()["control"]
    g = control["normal"]
    d, s_min = control["d"], control["s_min"]

    def slope(s):
        return 2.0 / s - 2.0 * d * d / s**3

    def law(swarm):
        q, p = swarm["positions"], swarm["velocities"]
        indptr, indices = swarm["indptr"], swarm["indices"]
        n = len(q)
        rows = np.repeat(np.arange(n), np.diff(indptr))
        delta = q[rows] - q[indices]
        s = np.linalg.norm(delta, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = np.where(s > 0.0, slope(np.maximum(s, s_min)) / s, 0.0)
        potential = np.zeros((n, 3))
        np.add.at(potential, rows, factor[:, None] * delta)
        neighbours_p = np.zeros((n, 3))
        np.add.at(neighbours_p, rows, p[indices])
        consensus = np.diff(indptr)[:, None] * p - neighbours_p
        return (-g["c1"] * consensus - g["c2"] * potential
                - g["c4"] * (p - swarm["leader_velocity"]) - g["c5"] * (q - swarm["leader_position"]))

    return law


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_normal_flocking_in_numpy_flies_as_the_built_in_law(case):
    scenario = wingflock.load_scenario(PAPER / f"{case}.yaml")
    built_in = wingflock.run(scenario, method="normal", seed=2)
    mine = wingflock.run(scenario, flocking=normal_flocking(scenario), avoidance="apf", seed=2)
    assert mine.summary["variant"] == "law+apf"
    for key in ("kappa_bar", "e_q_bar", "e_h_bar", "Lambda", "lambda2_mean", "min_separation",
                "min_obstacle_clearance"):
        assert mine.metrics[key] == pytest.approx(built_in.metrics[key], rel=1e-9, abs=1e-9), key


def test_the_controller_sees_the_swarm_as_documented():
    seen = []

    def law(swarm):
        seen.append({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in swarm.items()})
        assert not swarm["positions"].flags.writeable
        return np.zeros((len(swarm["positions"]), 3))

    sim = wingflock.Simulation(PAPER / "case1.yaml", flocking=law)
    first = sim.positions.copy()
    sim.step(3)
    assert [s["step"] for s in seen] == [0, 1, 2]
    assert seen[1]["t"] == pytest.approx(0.025)
    np.testing.assert_array_equal(seen[0]["positions"], first)
    assert set(seen[0]) == {"t", "step", "ids", "positions", "velocities", "indptr", "indices",
                            "leader_position", "leader_velocity", "obstacles"}
    assert seen[0]["obstacles"][0]["shape"] in ("sphere", "cylinder")
    np.testing.assert_array_equal(seen[0]["ids"], np.arange(20))


def test_a_controller_runs_in_a_batch_on_any_number_of_threads():
    scenario = wingflock.load_scenario(PAPER / "case1.yaml", overrides={"simulation.duration": 3})
    runs = [{"scenario": scenario, "flocking": normal_flocking(scenario), "seed": s} for s in (1, 2, 3)]
    one = wingflock.run_many(runs, threads=1)
    three = wingflock.run_many(runs, threads=3)
    assert [r.summary for r in one] == [r.summary for r in three]


def test_a_failing_controller_stops_the_run_naming_the_step():
    def raises(swarm):
        if swarm["step"] == 5:
            raise KeyError("no such gain")
        return np.zeros((20, 3))

    with pytest.raises(wingflock.ControllerError, match=r"`raises` failed at step 5 \(t = 0.125 s\)") as e:
        wingflock.run(PAPER / "case1.yaml", flocking=raises)
    assert isinstance(e.value.__cause__, KeyError)
    assert e.value.__cause__.__traceback__ is not None

    def wrong_shape(swarm):
        return np.zeros((3, 20))

    with pytest.raises(wingflock.ControllerError, match=r"step 0") as e:
        wingflock.run(PAPER / "case1.yaml", flocking=wrong_shape)
    assert "expected an array of shape (20, 3)" in str(e.value.__cause__)

    def not_finite(swarm):
        u = np.zeros((20, 3))
        u[4, 1] = np.nan
        return u

    with pytest.raises(wingflock.ControllerError) as e:
        wingflock.Simulation(PAPER / "case1.yaml", flocking=not_finite).step()
    assert "non-finite acceleration" in str(e.value.__cause__) and "UAV 4" in str(e.value.__cause__)

    sim = wingflock.Simulation(PAPER / "case1.yaml", flocking=raises).step(5)
    before = sim.state().hash
    with pytest.raises(wingflock.ControllerError):
        sim.step()
    assert sim.step_index == 5 and sim.state().hash == before  # the failed step changed nothing
