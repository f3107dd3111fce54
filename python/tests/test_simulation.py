"""Step by step from Python: views, graph, metrics, save and restore."""
import numpy as np
import pytest

import wingflock
from conftest import PAPER


def test_stepping_to_the_end_gives_the_runs_state_and_metrics():
    scenario = wingflock.load_scenario(PAPER / "case1.yaml", overrides={"simulation.duration": 5})
    result = wingflock.run(scenario)
    sim = wingflock.Simulation(scenario)
    assert sim.metrics() is None and sim.t == 0.0
    kappa = []
    for _ in range(scenario.steps):
        sim.step()
        kappa.append(sim.metrics()["kappa"])
    np.testing.assert_array_equal(kappa, result.series["kappa"])
    assert sim.t == 5.0 and sim.step_index == 200
    np.testing.assert_array_equal(sim.positions[:, 2], result.states["h"][-1])
    np.testing.assert_array_equal(sim.headings, result.states["psi"][-1])
    np.testing.assert_array_equal(sim.commands[:, 0], result.states["V_c"][-1])


def test_the_views_are_read_only_and_stay_where_they_are():
    sim = wingflock.Simulation(PAPER / "case2.yaml", seed=4)
    views = [sim.positions, sim.velocities, sim.headings, sim.airspeeds, sim.climb_rates, sim.commands]
    addresses = [v.__array_interface__["data"][0] for v in views]
    before = sim.positions.copy()
    sim.step(10)
    assert not np.array_equal(before, views[0])  # the view shows the new step
    for v, address, now in zip(views, addresses, [sim.positions, sim.velocities, sim.headings,
                                                  sim.airspeeds, sim.climb_rates, sim.commands]):
        assert now.__array_interface__["data"][0] == address
        assert not v.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            v[0] = 0.0
    assert sim.positions.shape == (20, 3) and sim.headings.shape == (20,)
    speed = np.hypot(sim.velocities[:, 0], sim.velocities[:, 1])
    np.testing.assert_allclose(speed, sim.airspeeds, rtol=1e-12)


def test_the_graph_is_every_pair_within_r():
    sim = wingflock.Simulation(PAPER / "case1.yaml", seed=2).step(100)
    indptr, indices = sim.graph()
    q = sim.positions
    r = sim.scenario.to_dict()["control"]["r"]
    distance = np.linalg.norm(q[:, None, :] - q[None, :, :], axis=2)
    expected = (distance <= r) & ~np.eye(len(q), dtype=bool)
    a = sim.adjacency().toarray().astype(bool)
    np.testing.assert_array_equal(a, expected)
    for i in range(len(q)):
        row = indices[indptr[i]:indptr[i + 1]]
        assert list(row) == sorted(row)
    leader_q, leader_p = sim.leader
    assert leader_q.shape == (3,) and leader_p.shape == (3,)


def test_a_large_swarms_views_are_in_uav_order():
    scale = PAPER.parent / "scale" / "case1.yaml"
    scenario = wingflock.load_scenario(scale, overrides={"swarm.n_uav": 400, "simulation.duration": 2})
    result = wingflock.run(scenario, states_every=1)
    sim = wingflock.Simulation(scenario).step(80)
    np.testing.assert_array_equal(sim.positions[:, 0], result.states["x"][-1])
    np.testing.assert_array_equal(sim.airspeeds, result.states["V"][-1])


def test_a_saved_state_goes_on_bit_for_bit():
    sim = wingflock.Simulation(PAPER / "case1.yaml", seed=7).step(300)
    saved = sim.state()
    assert saved.step == 300
    sim.step(200)
    end = sim.positions.copy()
    end_hash = sim.state().hash
    sim.set_state(saved)
    assert sim.t == saved.t
    sim.step(200)
    np.testing.assert_array_equal(sim.positions, end)
    assert sim.state().hash == end_hash
    other = wingflock.Simulation(PAPER / "case1.yaml", overrides={"swarm.n_uav": 10})
    with pytest.raises(ValueError, match="10 UAVs"):
        other.set_state(saved)
    with pytest.raises(ValueError):
        sim.step(-1)


def test_a_lost_uav_leaves_the_views_and_the_states():
    scenario = wingflock.load_scenario(PAPER / "case1.yaml", overrides={
        "simulation.duration": 2, "failures.events": "[{uav: 4, t: 1, mode: lost}]"})
    result = wingflock.run(scenario)
    lost = result.states["t"] >= 1.0
    assert lost.any() and not lost.all()
    assert np.isnan(result.states["x"][lost, 4]).all()
    assert np.isfinite(result.states["x"][~lost, 4]).all()
    assert np.isfinite(np.delete(result.states["x"], 4, axis=1)).all()
    sim = wingflock.Simulation(scenario).step(scenario.steps)
    assert sim.n_uav == 19 and sim.positions.shape == (19, 3)
    # The UAVs left, in id order: the run's last states less UAV 4.
    np.testing.assert_array_equal(sim.positions[:, 2], np.delete(result.states["h"][-1], 4))
