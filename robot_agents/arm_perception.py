"""The arm's `scan`: one segmented depth image of the table, back-projected to objects.

Seed 000 §V's robot saw the table with stereo vision; here one look-down camera
renders depth and a segmentation mask (PyBullet's software renderer), each
pixel of an object is back-projected to a 3-D point through the inverse of
projection x view, with Gaussian range noise along the ray, and each object's
points give its footprint (x, y extents), its top (z) and so its centre and size.
Only what the camera sees is reported: an object hidden or held is absent.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from .arm_world import ArmWorld, CameraSpec

NEAR, FAR = 0.1, 3.0


class TableCamera:
    def __init__(self, client: int, world: ArmWorld):
        self.client = client
        self.world = world
        c: CameraSpec = world.camera
        self.spec = c
        self.view = p.computeViewMatrix(c.eye, c.target, c.up)
        self.proj = p.computeProjectionMatrixFOV(c.fov_deg, c.width / c.height, NEAR, FAR)
        # PyBullet matrices are column-major 16-lists
        pv = np.array(self.proj).reshape(4, 4).T @ np.array(self.view).reshape(4, 4).T
        self.inv_pv = np.linalg.inv(pv)
        self.eye = np.array(c.eye)
        self.half_fov_tan = np.tan(np.radians(c.fov_deg) / 2)
        self.rng = np.random.default_rng(c.seed)
        self.renders = 0

    def points(self, bodies: dict[str, int]) -> dict[str, np.ndarray]:
        """World points (n, 3) of each body the camera sees."""
        c = self.spec
        _, _, _, depth, seg = p.getCameraImage(c.width, c.height, self.view, self.proj,
                                               renderer=p.ER_TINY_RENDERER, physicsClientId=self.client)
        self.renders += 1
        depth = np.asarray(depth, float).reshape(c.height, c.width)
        seg = np.asarray(seg).reshape(c.height, c.width)
        out = {}
        for oid, body in bodies.items():
            rows, cols = np.nonzero(seg == body)
            if rows.size == 0:
                continue
            # TinyRenderer's pixel (row, col) covers ndc x from col/w and y down from row/h:
            # sampled there, the centres of the table's objects come back within ~2 mm.
            x_ndc = cols / c.width * 2 - 1
            y_ndc = 1 - (rows + 1) / c.height * 2
            z_ndc = depth[rows, cols] * 2 - 1
            h = self.inv_pv @ np.stack([x_ndc, y_ndc, z_ndc, np.ones_like(x_ndc)])
            pts = (h[:3] / h[3]).T
            ray = pts - self.eye
            ray /= np.linalg.norm(ray, axis=1, keepdims=True)
            out[oid] = pts + ray * self.rng.normal(0.0, c.depth_noise_m, (len(pts), 1))
        return out

    def scan(self, bodies: dict[str, int], classes: dict[str, str]) -> list[dict]:
        """Objects as Perception wants them: id, cls, position (centre), size."""
        top = self.world.table_top
        found = []
        for oid, pts in self.points(bodies).items():
            lo = pts[:, :2].min(axis=0)
            hi = pts[:, :2].max(axis=0)
            z_top = float(np.median(pts[pts[:, 2] > pts[:, 2].max() - 0.01, 2]))
            height = max(z_top - top, 0.0)
            # extreme pixel centres lie half a pixel inside the object's outline on each side
            pixel = 2 * np.linalg.norm(self.eye - pts.mean(axis=0)) * self.half_fov_tan / self.spec.width
            lo, hi = lo - pixel / 2, hi + pixel / 2
            centre = ((lo + hi) / 2).tolist() + [top + height / 2]
            found.append({"id": oid, "cls": classes[oid],
                          "position": tuple(round(v, 4) for v in centre),
                          "size": tuple(round(float(v), 4) for v in (*(hi - lo), height))})
        return sorted(found, key=lambda o: o["id"])
