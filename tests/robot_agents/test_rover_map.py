"""The rover's occupancy grid and A* on their own."""

from __future__ import annotations

import math

import numpy as np

from robot_agents.rover_map import OccupancyGrid


def _wall_grid() -> OccupancyGrid:
    g = OccupancyGrid((0.0, 0.0), (6.0, 6.0))
    ys = np.arange(0.05, 4.0, 0.05)                      # a wall at x = 3 from y = 0 to 4
    for _ in range(2):
        g.add_rays(np.tile([1.0, 3.0], (len(ys), 1)), np.stack([np.full_like(ys, 3.0), ys], 1),
                   np.ones(len(ys), bool))
    return g


def test_hits_mark_cells_and_rays_clear_the_cells_before_them():
    g = _wall_grid()
    assert g.logodds[g.index((3.0, 2.0))] > 0.5
    assert g.logodds[g.index((2.0, 3.0))] < 0.0
    assert g.logodds[g.index((5.0, 5.0))] == 0.0         # never seen: unknown


def test_a_star_goes_around_the_wall_keeping_clear():
    g = _wall_grid()
    path = g.plan((1.0, 2.0), (5.0, 2.0))
    assert path is not None and path[-1] == (5.0, 2.0)
    assert max(y for _, y in path) > 4.0                 # around the wall's open end
    assert not g.path_blocked(path)
    length = sum(math.dist(a, b) for a, b in zip([(1.0, 2.0)] + path, path))
    assert length < 9.0


def test_no_path_into_an_obstacle_and_leaving_from_near_one():
    g = _wall_grid()
    assert g.plan((1.0, 2.0), (3.0, 2.0)) is None
    assert g.plan((2.85, 2.0), (1.0, 2.0)) is not None  # start inside the inflation: it may leave
    g.add_obstacles([(5.0, y) for y in np.arange(0.0, 6.0, 0.05)])
    assert g.plan((1.0, 2.0), (5.5, 2.0)) is None        # walled off completely
