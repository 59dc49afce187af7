"""ORCA in numba (sim/orca_kernel.py, sim/orca_tree_kernel.py) against RVO2 as pyrvo builds it,
the reference: the same obstacle vertices after the tree's cuts, and step after step the same
positions and velocities of every agent, to the bit (float32 both), in open space and among walls,
in dense crowds (collisions: the cut-off circle of one step), with 0, 1, 3 and 10 neighbours, with
and without a robot agent set from outside at every step."""

from __future__ import annotations

import numpy as np
import pytest

from soadwa_cli import accel
from soadwa_cli.sim.crowds import orca_available

pytestmark = [pytest.mark.kernel_contract,
              pytest.mark.skipif(not accel.numba_available(), reason="numba missing or SOADWA_REFERENCE set"),
              pytest.mark.skipif(not orca_available(), reason="pyrvo missing")]

if accel.numba_available():
    from soadwa_cli.sim import orca_kernel as ok
    from soadwa_cli.sim import orca_tree_kernel as ot

NEIGHBOR_DIST, TIME_HORIZON, TIME_HORIZON_OBST, DT = 10.0, 5.0, 5.0, 0.1


def _world(seed: int, n_agents: int, n_rects: int, spread: float):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 20 * spread, (n_agents, 2))
    vel = rng.uniform(-1, 1, (n_agents, 2))
    rad, vmax = rng.uniform(0.2, 0.4, n_agents), rng.uniform(0.5, 1.5, n_agents)
    rects = []
    for _ in range(n_rects):  # overlapping ones too: the tree cuts their edges
        x, y = rng.uniform(0, 20, 2)
        w, h = rng.uniform(0.5, 4, 2)
        rects.append([(x, y), (x + w, y), (x + w, y + h), (x, y + h)])
    return rng, pos, vel, rad, vmax, rects


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n_agents, n_rects, robot, neighbors, spread",
                         [(12, 6, True, 10, 1.0), (3, 0, False, 10, 1.0), (20, 10, True, 10, 1.0),
                          (1, 3, False, 10, 1.0), (25, 8, True, 3, 0.25), (15, 12, True, 0, 0.5),
                          (30, 4, True, 1, 0.15)])
def test_the_kernel_steps_the_agents_as_rvo2(seed, n_agents, n_rects, robot, neighbors, spread):
    import pyrvo

    rng, pos, vel, rad, vmax, rects = _world(seed, n_agents, n_rects, spread)
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(DT)
    for i in range(n_agents):
        sim.add_agent(tuple(pos[i]), NEIGHBOR_DIST, neighbors, TIME_HORIZON, TIME_HORIZON_OBST, float(rad[i]),
                      float(vmax[i]), tuple(vel[i]))
    for r in rects:
        sim.add_obstacle(r)
    if rects:
        sim.process_obstacles()
    vertices = np.array([v for r in rects for v in r], np.float32).reshape(-1, 2)
    obst, topo, n_vert = ot.add_obstacles(vertices, np.full(len(rects), 4, np.int64))
    root, n_vert, obst, topo = ot.build_obstacle_tree(obst, topo, n_vert)
    assert n_vert == sim.get_num_obstacle_vertices()
    for v in range(n_vert):  # the cuts made the same vertices, linked alike
        assert tuple(obst[v, :2].astype(float)) == sim.get_obstacle_vertex(v).to_tuple()
        assert (topo[v, ot.NEXT], topo[v, ot.PREV]) == (sim.get_next_obstacle_vertex(v),
                                                        sim.get_prev_obstacle_vertex(v))
    n = n_agents + robot
    agents = np.zeros((n, ot.N_AGENT), np.float32)
    agents[:n_agents, ot.PX], agents[:n_agents, ot.PY] = pos[:, 0], pos[:, 1]
    agents[:n_agents, ot.VX], agents[:n_agents, ot.VY] = vel[:, 0], vel[:, 1]
    agents[:n_agents, ot.RAD], agents[:n_agents, ot.VMAX] = rad, vmax
    agents[:, ot.NDIST], agents[:, ot.TH], agents[:, ot.THO] = NEIGHBOR_DIST, TIME_HORIZON, TIME_HORIZON_OBST
    state = np.zeros(ot.KD_ORDER + n, np.int64)
    state[ot.S_WALKERS], state[ot.S_AGENTS], state[ot.S_MAX_NEIGHBORS] = n_agents, n, neighbors
    state[ot.S_VERTICES], state[ot.S_ROOT] = n_vert, root
    state[ot.KD_ORDER:] = np.arange(n)
    robot_agent = None
    for _ in range(100):
        pref = rng.uniform(-1.2, 1.2, (n_agents, 2))
        for i in range(n_agents):
            sim.set_agent_pref_velocity(i, tuple(pref[i]))
        agents[:n_agents, ot.PVX], agents[:n_agents, ot.PVY] = pref[:, 0], pref[:, 1]
        if robot:  # as OrcaCrowd sets the robot's agent
            xy, v = rng.uniform(0, 20 * spread, 2), rng.uniform(-1, 1, 2)
            if robot_agent is None:
                robot_agent = sim.add_agent(tuple(xy), NEIGHBOR_DIST, neighbors, TIME_HORIZON, TIME_HORIZON_OBST,
                                            0.31, 1.0, tuple(v))
            sim.set_agent_position(robot_agent, tuple(xy))
            sim.set_agent_velocity(robot_agent, tuple(v))
            sim.set_agent_pref_velocity(robot_agent, tuple(v))
            agents[n_agents, [ot.PX, ot.PY, ot.VX, ot.VY, ot.PVX, ot.PVY, ot.RAD, ot.VMAX]] = (*xy, *v, *v, 0.31, 1.0)
        sim.do_step()
        ok.do_step(agents, state, obst, topo, np.float32(DT))
        got = agents[:, [ot.PX, ot.PY, ot.VX, ot.VY]].astype(float)
        ref = np.array([sim.get_agent_position(i).to_tuple() + sim.get_agent_velocity(i).to_tuple()
                        for i in range(n)])
        np.testing.assert_array_equal(got, ref)


def _lattice_agents(rng, n: int, neighbors: int):
    """n agents on integer points of a 6 x 6 lattice (many equal distances), as do_step holds them."""
    cells = rng.choice(36, size=n, replace=False)
    agents = np.zeros((n, ot.N_AGENT), np.float32)
    agents[:, ot.PX], agents[:, ot.PY] = cells % 6, cells // 6
    agents[:, ot.NDIST] = NEIGHBOR_DIST
    state = np.zeros(ot.KD_ORDER + n, np.int64)
    state[ot.S_AGENTS], state[ot.S_MAX_NEIGHBORS] = n, neighbors
    state[ot.KD_ORDER:] = rng.permutation(n)
    return agents, state


@pytest.mark.parametrize("neighbors", [1, 3, 10])
def test_the_direct_neighbour_search_is_the_trees_or_defers_to_it(neighbors):
    """agent_neighbors without the tree (every agent in index order): the tree's list where the
    distances that decide it differ, and equal_distances true (the tree decides) where two are
    equal; both cases occur."""
    rng = np.random.default_rng(neighbors)
    deferred = direct = 0
    for _ in range(200):
        n = int(rng.integers(2, 20))
        agents, state = _lattice_agents(rng, n, neighbors)
        if rng.random() < 0.5:  # off the lattice: distinct distances
            agents[:, [ot.PX, ot.PY]] += rng.uniform(-0.3, 0.3, (n, 2)).astype(np.float32)
        order = state[ot.KD_ORDER:].copy()
        nodes = 2 * n - 1
        t = [np.zeros(nodes, np.int64) for _ in range(4)] + [np.zeros((nodes, 4), np.float32)]
        ot.build_agent_tree(agents, order, n, *t)
        stacks = (np.empty(4 * n + 4, np.int64), np.empty(4 * n + 4, np.int64), np.empty(4 * n + 4, np.float32))
        range_sq = np.float32(NEIGHBOR_DIST) * np.float32(NEIGHBOR_DIST)
        for a in range(n):
            tree_d, tree_i = np.zeros(neighbors + 1, np.float32), np.zeros(neighbors + 1, np.int64)
            count = ot.agent_neighbors(agents, a, order, *t, range_sq, neighbors, tree_d, tree_i, *stacks, False)
            got_d, got_i = np.zeros(neighbors + 1, np.float32), np.zeros(neighbors + 1, np.int64)
            got = ot.agent_neighbors(agents, a, order, *t, range_sq, neighbors, got_d, got_i, *stacks, True)
            kept = np.sort(tree_d[:count])
            if ot.equal_distances(agents, a, n, got, neighbors, got_d):
                deferred += 1
                others = np.delete(np.hypot(*(agents[:, [ot.PX, ot.PY]] - agents[a, [ot.PX, ot.PY]]).T), a)
                assert len(np.unique(kept)) < count or np.sum(others ** 2 <= kept[-1] + 1e-4) > count
            else:
                direct += 1
                assert got == count and (got_i[:got] == tree_i[:count]).all() and (got_d[:got] == tree_d[:count]).all()
    assert deferred > 50 and direct > 50


def test_rvo2_is_matched_where_neighbours_are_equally_far():
    """Agents on lattice points (equal distances everywhere): the steps stay RVO2's to the bit,
    where the tree's visiting order decides which neighbour comes first or is kept."""
    import pyrvo

    rng = np.random.default_rng(7)
    for neighbors in (2, 4):
        agents, state = _lattice_agents(rng, 16, neighbors)
        state[ot.KD_ORDER:], state[ot.S_ROOT] = np.arange(16), -1  # no obstacles
        agents[:, ot.TH], agents[:, ot.THO], agents[:, ot.RAD], agents[:, ot.VMAX] = TIME_HORIZON, TIME_HORIZON_OBST, 0.3, 1.0
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(DT)
        for i in range(16):
            sim.add_agent((float(agents[i, ot.PX]), float(agents[i, ot.PY])), NEIGHBOR_DIST, neighbors, TIME_HORIZON,
                          TIME_HORIZON_OBST, 0.3, 1.0, (0.0, 0.0))
        for _ in range(20):
            pref = rng.uniform(-1, 1, (16, 2)).round(1)
            for i in range(16):
                sim.set_agent_pref_velocity(i, tuple(pref[i]))
            agents[:, ot.PVX], agents[:, ot.PVY] = pref[:, 0], pref[:, 1]
            sim.do_step()
            ok.do_step(agents, state, np.zeros((0, 4), np.float32), np.full((0, 6), -1, np.int64), np.float32(DT))
            ref = np.array([sim.get_agent_position(i).to_tuple() + sim.get_agent_velocity(i).to_tuple()
                            for i in range(16)])
            np.testing.assert_array_equal(agents[:, [ot.PX, ot.PY, ot.VX, ot.VY]].astype(float), ref)


def test_an_orca_crowd_needs_no_rvo2_simulator_in_the_kernel():
    """OrcaCrowd(simulate=False) holds the state the kernel starts from: RVO2's float32 one."""
    from soadwa_cli.grids.grid import GridMap
    from soadwa_cli.sim.crowds import OrcaCrowd, OrcaParams
    from soadwa_cli.sim.world import CrowdSpec, Pedestrian, World

    occ = np.zeros((12, 24), bool)
    occ[0, :] = occ[-1, :] = True
    occ[4:8, 10] = True
    world = World(GridMap(occ), np.zeros_like(occ), (Pedestrian((14.1, 10.3), (14.0, 1.5), 0.913, mode="respawn"),
                                                     Pedestrian((7.0, 1.5), (7.0, 10.0), 0.7, offset_s=-3.3)),
                  CrowdSpec("orca", True, OrcaParams(), np.random.SeedSequence(1)))
    with_sim, without = OrcaCrowd(world, 0.1), OrcaCrowd(world, 0.1, simulate=False)
    assert without.sim is None
    for a, b in zip(with_sim.states_at_start(), without.states_at_start()):
        np.testing.assert_array_equal(a, b)
    assert with_sim.obstacle_polygons() == without.obstacle_polygons() and with_sim.rectangles
    state = ok.initial_state(without)
    assert state["orca_i"][ot.S_VERTICES] == with_sim.sim.get_num_obstacle_vertices()
