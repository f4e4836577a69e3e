"""A rendered tiled wall in front of the arm, and the wrist camera that looks at it.

The wall frame ``w`` has its origin at the texture's top-left pixel centre, x along the
rows (the arm's right, base −y), y down (base −z), z into the wall (base +x): a camera
facing the wall upright sees it with ``c_R_w = I``. Tiles are square, ``TILE_PX`` texture
pixels wide with ``GROUT_PX`` of grout between them, so every edge falls on a pixel
boundary and the tile geometry is exact.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from eyehand.servo.se3 import inv_pose
from eyehand.vision.camera import PinholeCamera
from eyehand.vision.render import render_plane

METRES_PER_PIXEL = 0.0005
TILE_PX, GROUT_PX = 100, 8
TILE_GRAY, GROUT_GRAY = 205, 55
RENDER_SUPERSAMPLE = 2

#: The wrist camera on the tool frame: 6 cm behind the tool point and 3 cm above the jaws
#: (tool −x is up when the jaws hang vertically), looking along the approach axis, image x
#: along tool −y and image y along tool x.
TOOL_T_CAMERA = np.array([
    [0.0, 1.0, 0.0, -0.03],
    [-1.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, -0.06],
    [0.0, 0.0, 0.0, 1.0],
])


def wrist_camera() -> PinholeCamera:
    """640×480, 60° horizontal field of view, ideal lens."""
    return PinholeCamera.from_fov(640, 480, 60.0)


@dataclass(frozen=True)
class TiledWall:
    """A vertical tiled wall facing the arm.

    Parameters
    ----------
    distance : float
        Distance of the wall plane from the base, along base +x (m).
    rows, cols : int
        Number of tiles.
    centre_tile : (int, int)
        (row, col) of the tile whose centre sits straight ahead of the base (y = 0).
    centre_height : float
        Height of that tile's centre above the base (m).
    """

    distance: float = 0.42
    rows: int = 9
    cols: int = 11
    centre_tile: tuple = (4, 5)
    centre_height: float = 0.25

    @property
    def pitch(self) -> float:
        return (TILE_PX + GROUT_PX) * METRES_PER_PIXEL

    @property
    def side(self) -> float:
        """Tile side (m)."""
        return TILE_PX * METRES_PER_PIXEL

    def tile_centre_w(self, row: int, col: int) -> np.ndarray:
        """Centre of tile (row, col) in the wall frame (m)."""
        if not (0 <= row < self.rows and 0 <= col < self.cols):
            raise ValueError(f"tile ({row}, {col}) is outside the {self.rows}x{self.cols} wall")
        # Tile pixels span [k·pitch + grout/2, k·pitch + grout/2 + tile) in texture pixels,
        # and texture pixel i covers wall x in [(i − ½) s, (i + ½) s].
        c = lambda k: (k * (TILE_PX + GROUT_PX) + GROUT_PX / 2 + (TILE_PX - 1) / 2) * METRES_PER_PIXEL
        return np.array([c(col), c(row), 0.0])

    @cached_property
    def base_T_w(self) -> np.ndarray:
        centre = self.tile_centre_w(*self.centre_tile)
        T = np.zeros((4, 4))
        T[:3, 0] = [0.0, -1.0, 0.0]
        T[:3, 1] = [0.0, 0.0, -1.0]
        T[:3, 2] = [1.0, 0.0, 0.0]
        T[3, 3] = 1.0
        T[:3, 3] = [self.distance, 0.0, self.centre_height] - T[:3, :3] @ centre
        return T

    def base_T_tile(self, row: int, col: int) -> np.ndarray:
        """Pose of a tile's own frame (centre, axes of the wall frame) in the base frame."""
        T = self.base_T_w.copy()
        T[:3, 3] = self.base_T_w[:3, :3] @ self.tile_centre_w(row, col) + self.base_T_w[:3, 3]
        return T

    @cached_property
    def texture(self) -> np.ndarray:
        pitch = TILE_PX + GROUT_PX
        tex = np.full((self.rows * pitch, self.cols * pitch), GROUT_GRAY, dtype=np.uint8)
        for r in range(self.rows):
            for c in range(self.cols):
                y0, x0 = r * pitch + GROUT_PX // 2, c * pitch + GROUT_PX // 2
                tex[y0:y0 + TILE_PX, x0:x0 + TILE_PX] = TILE_GRAY
        return tex

    def render(self, camera: PinholeCamera, base_T_c) -> np.ndarray:
        """The camera's view of the wall, ``(H, W)`` uint8."""
        c_T_w = inv_pose(base_T_c) @ self.base_T_w
        return render_plane(self.texture, camera, c_T_w, METRES_PER_PIXEL, background=0,
                            supersample=RENDER_SUPERSAMPLE)

    def pregrasp_tool_pose(self, row: int, col: int, standoff: float = 0.08) -> np.ndarray:
        """``base_T_tool`` in front of tile (row, col): tool point ``standoff`` metres from the
        tile centre along the wall normal, approach axis into the wall, jaws vertical."""
        tile = self.base_T_tile(row, col)
        T = np.eye(4)
        # tool x = wall y (down), tool y = −wall x, tool z = wall z (into the wall)
        R_w = tile[:3, :3]
        T[:3, :3] = np.column_stack([R_w[:, 1], -R_w[:, 0], R_w[:, 2]])
        T[:3, 3] = tile[:3, 3] - standoff * R_w[:, 2]
        return T
