"""Survey: photograph the wall, inspect the photo, and say where each tile to replace is.

Only the photo and the camera's calibration (intrinsics, ``world_T_overview``) enter here:
``inspect_image`` decides, and every tile's pose comes from ``solvePnP`` on its inspected
corners. The lattice measure :func:`seat_in_lattice` places one tile against the lattice
of its neighbours in the same photo (a homography fitted to their corners), which is how
the set step aims and the verify step measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from eyehand.inspect.pipeline import InspectConfig, inspect_image
from eyehand.servo.pose import square_corners, tile_pose_from_corners

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class SurveyTile:
    """One inspected tile. ``row, col`` index the photo's lattice (row 0 at the top);
    ``world_T_tile`` is its face's pose from solvePnP (tile frame: x right, y down, z into
    the wall, as seen from the camera)."""

    row: int
    col: int
    corners: np.ndarray
    decision: str
    reasons: tuple
    crack_mm: float
    world_T_tile: np.ndarray

    def to_dict(self) -> dict:
        return {"row": self.row, "col": self.col, "decision": self.decision, "reasons": list(self.reasons),
                "crack_length_mm": round(self.crack_mm, 2),
                "corners_px": np.round(self.corners, 2).tolist(),
                "position_m": np.round(self.world_T_tile[:3, 3], 5).tolist()}


@dataclass(frozen=True)
class Survey:
    """What one photo says: the inspection and the located whole tiles."""

    image: np.ndarray
    inspection: object  # ImageResult
    tiles: tuple

    @property
    def ok(self) -> bool:
        return self.inspection.status == "ok"

    @property
    def to_replace(self) -> list:
        return [t for t in self.tiles if t.decision == "replace"]

    def tile_at(self, world_point, within: float) -> SurveyTile | None:
        """The located tile nearest ``world_point`` if closer than ``within`` (m)."""
        best = min(self.tiles, key=lambda t: np.linalg.norm(t.world_T_tile[:3, 3] - world_point), default=None)
        if best is None or np.linalg.norm(best.world_T_tile[:3, 3] - world_point) > within:
            return None
        return best

    def to_dict(self) -> dict:
        r = self.inspection
        return {"schema_version": SCHEMA_VERSION, "status": r.status, "error": r.error,
                "tiles_found": len(self.tiles), "to_replace": [[t.row, t.col] for t in self.to_replace],
                "tiles": [t.to_dict() for t in self.tiles]}


def inspect_config(tile_size: float) -> InspectConfig:
    return InspectConfig(layout="wall", tile_size_mm=(tile_size * 1e3, tile_size * 1e3))


def survey(image: np.ndarray, camera, world_T_cam: np.ndarray, tile_size: float) -> Survey:
    """Inspect ``image`` (BGR) and locate every whole tile in the world."""
    result = inspect_image(image, inspect_config(tile_size))
    tiles = []
    for t in result.tiles:
        if t.partial:
            continue
        c_T_o = tile_pose_from_corners(camera, t.corners, tile_size, refine=1)
        tiles.append(SurveyTile(t.row, t.col, np.asarray(t.corners, float), t.decision, tuple(t.reasons),
                                float(t.crack.length_mm), world_T_cam @ c_T_o))
    return Survey(image, result, tuple(tiles))


@dataclass(frozen=True)
class LatticeSeat:
    """A tile's seat against its neighbours' lattice, in the wall plane: offset of its centre
    from its lattice cell's centre (m, x right, y down) and its in-plane rotation (rad)."""

    offset: tuple
    rotation: float
    neighbours: int

    @property
    def error(self) -> float:
        return float(np.hypot(*self.offset))

    def to_dict(self) -> dict:
        return {"offset_mm": [round(v * 1e3, 3) for v in self.offset], "error_mm": round(self.error * 1e3, 3),
                "rotation_deg": round(float(np.degrees(self.rotation)), 3), "neighbours": self.neighbours}


def seat_in_lattice(tiles, target_corners: np.ndarray, cell: tuple, tile_size: float,
                    pitch: float, exclude: tuple | None = None) -> LatticeSeat | None:
    """Measure the quad ``target_corners`` (image px, TL TR BR BL) against lattice cell
    ``cell`` = (row, col) of the other ``tiles`` (:class:`SurveyTile`, same photo).

    The wall plane is mapped from the image by the homography that sends the neighbours'
    corners to their nominal lattice corners (``pitch`` apart, ``tile_size`` wide); the
    homography is fitted to every neighbour except ``exclude`` (the cell being measured).
    """
    src, dst = [], []
    nominal = square_corners(tile_size)[:, :2]
    for t in tiles:
        if exclude is not None and (t.row, t.col) == tuple(exclude):
            continue
        src.append(t.corners)
        dst.append(nominal + [t.col * pitch, t.row * pitch])
    if len(src) < 2:
        return None
    H, _ = cv2.findHomography(np.concatenate(src), np.concatenate(dst), 0)
    if H is None:
        return None
    pts = cv2.perspectiveTransform(np.asarray(target_corners, np.float64)[None], H)[0]
    centre = pts.mean(axis=0) - [cell[1] * pitch, cell[0] * pitch]
    # Rotation: least-squares angle that turns the nominal square onto the measured one.
    d = pts - pts.mean(axis=0)
    angle = float(np.arctan2(np.sum(nominal[:, 0] * d[:, 1] - nominal[:, 1] * d[:, 0]),
                             np.sum(nominal[:, 0] * d[:, 0] + nominal[:, 1] * d[:, 1])))
    return LatticeSeat((float(centre[0]), float(centre[1])), angle, len(src))
