"""The rover's occupancy grid, built from its own range readings, and A* on it.

Cells hold log-odds of being occupied: a range hit adds ``HIT``, the cells a ray
crossed before its hit subtract ``MISS`` (unknown = 0 counts as free, so the
planner is optimistic and replans when the map changes). Obstacles are grown by
the rover's half-width (``hard_m``: never entered) and by its turning radius
(``inflate_m``: entered only at ten times the cost), so a path is a path for the
rover's centre and still leaves a cell that is merely close to an obstacle.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy import ndimage

HIT, MISS, CLAMP, OCCUPIED = 0.9, 0.3, 4.0, 0.5
NEAR_COST = 10.0


class OccupancyGrid:
    def __init__(self, lo: tuple[float, float], hi: tuple[float, float], cell: float = 0.1,
                 hard_m: float = 0.22, inflate_m: float = 0.40):
        self.lo = np.asarray(lo, float)
        self.cell = cell
        self.shape = tuple(int(math.ceil((h - l) / cell)) for l, h in zip(lo, hi))
        self.logodds = np.zeros(self.shape, np.float32)
        self.hard_cells = int(math.ceil(hard_m / cell))
        self.inflate_cells = int(math.ceil(inflate_m / cell))
        self._blocked: tuple[np.ndarray, np.ndarray] | None = None

    def index(self, xy) -> tuple[int, int]:
        i, j = ((np.asarray(xy, float) - self.lo) / self.cell).astype(int)
        return int(i), int(j)

    def center(self, ij) -> tuple[float, float]:
        return tuple(float(v) for v in self.lo + (np.asarray(ij) + 0.5) * self.cell)

    def inside(self, ij) -> bool:
        return 0 <= ij[0] < self.shape[0] and 0 <= ij[1] < self.shape[1]

    def _cells(self, pts: np.ndarray) -> np.ndarray:
        ij = ((pts - self.lo) / self.cell).astype(int)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < self.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < self.shape[1])
        return ij[ok]

    def add_rays(self, origins: np.ndarray, ends: np.ndarray, hits: np.ndarray) -> None:
        """Ray hits mark their end cell; the cells before it are seen free."""
        n = max(1, int(np.linalg.norm(ends - origins, axis=1).max() / (self.cell * 0.5)))
        t = np.linspace(0.0, 1.0, n, endpoint=False)[None, :, None]
        free = self._cells((origins[:, None, :] + (ends - origins)[:, None, :] * t).reshape(-1, 2))
        crossed = np.zeros(self.shape, bool)   # a cell crossed by several rays is one miss
        crossed[free[:, 0], free[:, 1]] = True  # (a mask: a tenth of np.unique(axis=0)'s cost)
        self.logodds[crossed] -= MISS
        if hits.any():
            h = self._cells(ends[hits])
            self.logodds[h[:, 0], h[:, 1]] += HIT + MISS  # + MISS: offsets the miss its own ray may have left
        np.clip(self.logodds, -CLAMP, CLAMP, out=self.logodds)
        self._blocked = None

    def add_obstacles(self, points) -> None:
        """Points known to be untraversable (ledges seen by the drop sensors)."""
        if len(points):
            h = self._cells(np.asarray(points, float))
            self.logodds[h[:, 0], h[:, 1]] = CLAMP
            self._blocked = None

    def layers(self) -> tuple[np.ndarray, np.ndarray]:
        """(hard, near): cells the rover's centre must not enter / should avoid."""
        if self._blocked is None:
            occ = self.logodds > OCCUPIED
            if occ.any():
                dist = ndimage.distance_transform_edt(~occ)   # cells to the nearest occupied cell
                self._blocked = (dist <= self.hard_cells, dist <= self.inflate_cells)
            else:
                self._blocked = (occ, occ)
        return self._blocked

    def blocked(self) -> np.ndarray:
        return self.layers()[0]

    def path_blocked(self, path: list[tuple[float, float]]) -> bool:
        ij = self._cells(np.asarray(path, float))
        return bool(self.blocked()[ij[:, 0], ij[:, 1]].any())

    def _near_start(self, ij, s) -> bool:
        """Within the rover's own footprint of the start: it may leave a hard cell it is in."""
        return max(abs(ij[0] - s[0]), abs(ij[1] - s[1])) <= self.hard_cells + 1

    def plan(self, start_xy, goal_xy) -> list[tuple[float, float]] | None:
        """A* over 8-connected cells (hard cells excluded except the start's own
        neighbourhood, near cells at NEAR_COST per step)."""
        b, near = self.layers()
        s, g = self.index(start_xy), self.index(goal_xy)
        if not (self.inside(s) and self.inside(g)):
            return None
        if b[g]:
            return None
        steps = [(di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
        came: dict[tuple, tuple] = {}
        cost = {s: 0.0}
        heap = [(0.0, s)]
        while heap:
            _, cur = heapq.heappop(heap)
            if cur == g:
                break
            for di, dj, d in steps:
                nb = (cur[0] + di, cur[1] + dj)
                if not self.inside(nb) or (b[nb] and not self._near_start(nb, s)):
                    continue
                c = cost[cur] + d * (NEAR_COST if near[nb] else 1.0)
                if c < cost.get(nb, math.inf):
                    cost[nb] = c
                    came[nb] = cur
                    heapq.heappush(heap, (c + math.hypot(g[0] - nb[0], g[1] - nb[1]), nb))
        if g not in cost:
            return None
        cells = [g]
        while cells[-1] != s:
            cells.append(came[cells[-1]])
        path = [self.center(c) for c in reversed(cells)]
        path[-1] = (float(goal_xy[0]), float(goal_xy[1]))
        return path[1:] if len(path) > 1 else path
