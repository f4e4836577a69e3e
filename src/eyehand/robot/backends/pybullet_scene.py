"""Scene objects for the PyBullet arm: a tiled wall of removable tile bodies, and a tray.

The wall stands across base +x, facing the arm: a static backing board and, ``standoff``
in front of it, a grid of tiles. Each tile is its own dynamic body held to the world by a
fixed constraint (its "mortar"); :meth:`TileWall.release` cuts one tile loose, as the
replacement task does after the gripper has closed on it, and :meth:`TileWall.remove`
deletes a tile body altogether. The grout gaps between tiles leave room for the jaws.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p


@dataclass(frozen=True)
class TileWallSpec:
    """Geometry of the wall (m, kg). ``face_x`` is the backing board's front face."""

    rows: int = 3
    cols: int = 5
    tile_size: float = 0.03
    thickness: float = 0.008
    gap: float = 0.012
    standoff: float = 0.01
    face_x: float = 0.40
    center_y: float = 0.0
    bottom_z: float = 0.06
    tile_mass: float = 0.015
    friction: float = 1.0

    @property
    def pitch(self) -> float:
        return self.tile_size + self.gap

    def tile_center(self, row: int, col: int) -> np.ndarray:
        """World centre of tile (row from the bottom, col from −y to +y)."""
        x = self.face_x - self.standoff - self.thickness / 2
        y = self.center_y + (col - (self.cols - 1) / 2) * self.pitch
        z = self.bottom_z + self.gap + self.tile_size / 2 + row * self.pitch
        return np.array([x, y, z])


class TileWall:
    """The tile bodies of a :class:`TileWallSpec` in one PyBullet client."""

    def __init__(self, client: int, spec: TileWallSpec = TileWallSpec(),
                 rgba=(0.85, 0.85, 0.8, 1.0)):
        self.client, self.spec = client, spec
        height = spec.rows * spec.pitch + spec.gap
        width = spec.cols * spec.pitch + spec.gap
        half = [0.01, width / 2, height / 2]
        board = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
        board_vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.45, 0.4, 0.35, 1],
                                        physicsClientId=client)
        self.board = p.createMultiBody(0, board, board_vis,
                                       [spec.face_x + 0.01, spec.center_y, spec.bottom_z + height / 2],
                                       physicsClientId=client)
        tile_half = [spec.thickness / 2, spec.tile_size / 2, spec.tile_size / 2]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=tile_half, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=tile_half, rgbaColor=list(rgba),
                                  physicsClientId=client)
        self.bodies: dict[tuple[int, int], int] = {}
        self.mortar: dict[tuple[int, int], int] = {}
        for r in range(spec.rows):
            for c in range(spec.cols):
                center = spec.tile_center(r, c)
                body = p.createMultiBody(spec.tile_mass, col, vis, center.tolist(), physicsClientId=client)
                p.changeDynamics(body, -1, lateralFriction=spec.friction, physicsClientId=client)
                self.bodies[(r, c)] = body
                self.mortar[(r, c)] = p.createConstraint(
                    body, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], center.tolist(),
                    physicsClientId=client)

    def tile_position(self, key: tuple[int, int]) -> np.ndarray:
        """Current world position of a tile's centre."""
        return np.array(p.getBasePositionAndOrientation(self.bodies[key], physicsClientId=self.client)[0])

    def tile_orientation(self, key: tuple[int, int]) -> np.ndarray:
        """Current ``world_R_tile`` (3×3)."""
        quat = p.getBasePositionAndOrientation(self.bodies[key], physicsClientId=self.client)[1]
        return np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)

    def release(self, key: tuple[int, int]) -> None:
        """Cut a tile's mortar: from now on only the gripper (or gravity) holds it."""
        cid = self.mortar.pop(key, None)
        if cid is not None:
            p.removeConstraint(cid, physicsClientId=self.client)

    def remove(self, key: tuple[int, int]) -> None:
        """Delete a tile body from the scene."""
        self.release(key)
        p.removeBody(self.bodies.pop(key), physicsClientId=self.client)


@dataclass(frozen=True)
class TraySpec:
    """A static open box on the table (m): inner size, wall height, floor thickness."""

    center: tuple[float, float] = (0.17, -0.25)
    inner: float = 0.09
    wall_height: float = 0.02
    floor: float = 0.005
    wall: float = 0.004


class Tray:
    """The tray bodies (static) of a :class:`TraySpec`."""

    def __init__(self, client: int, spec: TraySpec = TraySpec()):
        self.client, self.spec = client, spec
        cx, cy = spec.center
        half_out = spec.inner / 2 + spec.wall
        parts = [([half_out, half_out, spec.floor / 2], [cx, cy, spec.floor / 2])]
        zc = spec.floor + spec.wall_height / 2
        for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            off = spec.inner / 2 + spec.wall / 2
            half = ([spec.wall / 2, half_out, spec.wall_height / 2] if sx
                    else [half_out, spec.wall / 2, spec.wall_height / 2])
            parts.append((half, [cx + sx * off, cy + sy * off, zc]))
        self.bodies = []
        for half, pos in parts:
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.2, 0.35, 0.7, 1],
                                      physicsClientId=client)
            self.bodies.append(p.createMultiBody(0, shape, vis, pos, physicsClientId=client))

    def contains(self, point: np.ndarray) -> bool:
        """Whether a point lies inside the tray's inner box, below its rim."""
        cx, cy = self.spec.center
        half = self.spec.inner / 2
        return bool(abs(point[0] - cx) <= half and abs(point[1] - cy) <= half
                    and 0.0 <= point[2] <= self.spec.floor + self.spec.wall_height)
