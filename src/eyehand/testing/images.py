"""The image factories behind the plugin's fixtures, usable without pytest too.

Each is a thin, seeded front to a generator in :mod:`eyehand.datasets` that states its
parameters in the units a test thinks in (tiles, millimetres, degrees, pixels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eyehand.datasets.synthetic import TEXTURES, CrackTruth, SyntheticWall, generate_wall

BONDS = ("stack",)


def make_tiled_wall(*, cols: int = 4, rows: float | None = None, tile_mm: float = 150.0,
                    aspect: float = 1.0, grout_mm: float = 6.0, bond: str = "stack",
                    tilt_deg: float = 0.0, roll_deg: float = 0.0, lighting: float = 0.0,
                    cracks: float = 0.0, texture: str | None = None,
                    image_size: tuple[int, int] = (640, 480), seed: int = 0) -> SyntheticWall:
    """A photo of a tiled wall and its exact truth.

    Parameters
    ----------
    cols : int
        Tile pitches across the photo (at zero tilt), at least 1.
    rows : float, optional
        Tile pitches down the photo; sets the photo's height from its width. By default
        the height is ``image_size[1]``. The generator shows at least 2.5 rows.
    tile_mm, aspect : float
        Tile face width in mm and width / height.
    grout_mm : float
        Grout joint width in mm.
    bond : {"stack"}
        Tile bond. Only stack bond (joints aligned in both directions) is generated;
        running bond is not available yet and raises ``ValueError``.
    tilt_deg, roll_deg : float
        Camera tilt away from face-on and roll about its axis, degrees.
    lighting : float
        0 for even light; 1 for the strongest gradient (25 % across) and vignetting (20 %)
        the generator draws.
    cracks : float
        Probability that each whole tile in view carries a crack (0 none, 1 all).
    texture : {"plain", "speckled", "marble"}, optional
        Tile face texture; drawn from the seed when omitted.
    image_size : (W, H)
        Photo size in pixels.
    seed : int
        Everything else (colours, noise, crack shapes, lattice phase) follows from it.

    Returns
    -------
    SyntheticWall
        ``image`` ((H, W, 3) uint8 BGR), ``crack_mask``, ``tiles`` (corners in image px,
        ``fully_visible``, crack truth in mm), ``tile_size_mm``, ``grout_mm`` and the
        camera.
    """
    if bond not in BONDS:
        raise ValueError(f"bond must be one of {BONDS} (running bond is not generated yet), got {bond!r}")
    if int(cols) < 1:
        raise ValueError(f"cols must be at least 1, got {cols}")
    if not 0 <= lighting <= 1:
        raise ValueError(f"lighting must be in [0, 1], got {lighting}")
    if not 0 <= cracks <= 1:
        raise ValueError(f"cracks must be a probability in [0, 1], got {cracks}")
    if texture is not None and texture not in TEXTURES:
        raise ValueError(f"texture must be one of {TEXTURES}, got {texture!r}")
    tile_h = tile_mm / aspect
    width, height = image_size
    if rows is not None:
        pitch_x, pitch_y = tile_mm + grout_mm, tile_h + grout_mm
        height = int(round(width * rows * pitch_y / (int(cols) * pitch_x)))
    return generate_wall(
        seed,
        image_size=(int(width), int(height)),
        cols_visible=(int(cols), int(cols)),
        tile_mm=(float(tile_mm), float(tile_mm)),
        aspects=(float(aspect),),
        # The generator takes grout as a fraction of the smaller tile side.
        grout_fraction=(grout_mm / min(tile_mm, tile_h),) * 2,
        tilt_deg=(float(tilt_deg),) * 2,
        roll_deg=(float(roll_deg),) * 2,
        lighting_gradient=(0.25 * lighting,) * 2,
        vignetting=(0.2 * lighting,) * 2,
        crack_probability=float(cracks),
        **({"textures": (texture,)} if texture else {}),
    )


@dataclass(frozen=True)
class CrackedTile:
    """One tile seen face-on with a crack.

    ``image`` (H, W, 3) uint8 BGR and ``mask`` (H, W) bool are cut from a generated wall
    photo along the tile's face edges; ``crack`` is the truth in face millimetres (origin
    at the face's top-left corner) and ``px_per_mm`` the photo's scale on the face.
    """

    image: np.ndarray
    mask: np.ndarray
    crack: CrackTruth
    px_per_mm: float
    tile_size_mm: tuple[float, float]
    seed: int


def make_cracked_tile(*, seed: int = 0, tile_px: int = 240, tile_mm: float = 150.0,
                      crack_width_px: tuple[float, float] = (2.0, 5.0)) -> CrackedTile:
    """A cracked tile about ``tile_px`` pixels wide, face-on, and its exact crack truth.

    The wall is photographed face-on with no roll, 3 tiles across, so a tile face is an
    axis-aligned rectangle in the photo and cutting it out is exact (no resampling).
    """
    cols = 3
    size = cols * tile_px
    wall = generate_wall(
        seed, image_size=(size, size), cols_visible=(cols, cols), tile_mm=(tile_mm, tile_mm),
        aspects=(1.0,), tilt_deg=(0.0, 0.0), roll_deg=(0.0, 0.0), crack_probability=1.0,
        crack_width_px=crack_width_px, lighting_gradient=(0.0, 0.0), vignetting=(0.0, 0.0),
    )
    cracked = [t for t in wall.tiles if t.fully_visible and t.crack is not None]
    if not cracked:  # every whole tile gets a crack at probability 1, unless it has no room
        raise RuntimeError(f"seed {seed}: no whole cracked tile in view; try another seed")
    centre = np.array(wall.image.shape[1::-1]) / 2
    tile = min(cracked, key=lambda t: np.linalg.norm(t.corners.mean(axis=0) - centre))
    # Corners are pixel-edge coordinates of the face (TL, TR, BR, BL); keep the pixels
    # whose centres lie inside.
    x0, y0 = np.ceil(tile.corners.min(axis=0) - 0.5).astype(int)
    x1, y1 = np.floor(tile.corners.max(axis=0) - 0.5).astype(int) + 1
    return CrackedTile(
        image=np.ascontiguousarray(wall.image[y0:y1, x0:x1]),
        mask=np.ascontiguousarray(wall.crack_mask[y0:y1, x0:x1]),
        crack=tile.crack,
        px_per_mm=tile.px_per_mm,
        tile_size_mm=wall.tile_size_mm,
        seed=int(seed),
    )


def make_ball_frame(*, u: float = 320.0, v: float = 240.0, radius_px: float = 12.0,
                    blur_px: float = 0.0, angle_deg: float = 0.0, noise_sigma: float = 2.0,
                    clutter: int = 0, seed: int = 0):
    """One 640 x 480 frame of the juggler's overhead camera showing one ball.

    Returns
    -------
    image : (480, 640, 3) uint8 ndarray, BGR
    truth : dict
        ``centre`` (u, v) px at mid-exposure, ``radius`` px, ``depth`` m.
    """
    from eyehand.datasets.balls import blurred_ball_frame, make_background

    background = make_background(clutter=clutter, seed=seed) if clutter else None
    return blurred_ball_frame(u, v, radius_px, blur_px, angle=np.radians(angle_deg),
                              background=background, noise_sigma=noise_sigma, seed=seed)
