"""The lattice finder against the generator's exact tile corners."""

import cv2
import numpy as np
import pytest

from eyehand.datasets.synthetic import generate_wall
from eyehand.inspect.grid import GridNotFound, find_grid


def _match(grid, wall):
    """Corner errors (px) of every fully visible true tile, and how many were found."""
    cells = grid.cells()
    centres = np.array([c.corners.mean(axis=0) for c in cells])
    errors, found, total = [], 0, 0
    for t in wall.tiles:
        if not t.fully_visible:
            continue
        total += 1
        k = int(np.argmin(np.linalg.norm(centres - t.corners.mean(axis=0), axis=1)))
        e = np.linalg.norm(cells[k].corners - t.corners, axis=1)
        if e.max() < 3 and not cells[k].partial:
            found += 1
            errors.extend(e)
    return np.array(errors), found, total


CASES = {
    "light grout, fronto-parallel": dict(dark_grout_probability=0.0, tilt_deg=(0, 0)),
    "dark grout": dict(dark_grout_probability=1.0),
    "tilted 25 degrees": dict(tilt_deg=(25, 25)),
    "rectangular tiles": dict(aspects=(2.0,)),
    "2x2 tiles": dict(cols_visible=(2, 2), aspects=(1.0,)),
    "marble": dict(textures=("marble",)),
}


@pytest.mark.parametrize("name", list(CASES))
def test_corners_found_and_accurate(name):
    for seed in (1, 2):
        wall = generate_wall(seed, image_size=(960, 720), **CASES[name])
        grid = find_grid(cv2.cvtColor(wall.image, cv2.COLOR_BGR2GRAY))
        errors, found, total = _match(grid, wall)
        assert found == total, f"{name} seed {seed}: {found}/{total} tiles"
        # Edges are located to a fraction of a pixel by half-contrast crossings; 1 px
        # leaves room for JPEG blocking and blur.
        assert np.median(errors) < 0.5 and errors.max() < 1.5


def test_thirty_by_thirty_tiles():
    wall = generate_wall(5, image_size=(1600, 1200), cols_visible=(30, 30), aspects=(1.0,), tilt_deg=(0, 10),
                         grout_fraction=(0.08, 0.08))
    grid = find_grid(cv2.cvtColor(wall.image, cv2.COLOR_BGR2GRAY))
    errors, found, total = _match(grid, wall)
    assert total >= 600
    assert found >= 0.99 * total
    assert np.median(errors) < 1.0


def test_partial_tiles_at_the_border_are_marked():
    wall = generate_wall(3, image_size=(960, 720))
    grid = find_grid(cv2.cvtColor(wall.image, cv2.COLOR_BGR2GRAY))
    cells = grid.cells()
    W, H = grid.image_size
    for c in cells:
        outside = (c.corners[:, 0] < -0.5) | (c.corners[:, 0] > W - 0.5) | (c.corners[:, 1] < -0.5) | (c.corners[:, 1] > H - 0.5)
        assert c.partial == bool(outside.any())
    assert any(c.partial for c in cells) and any(not c.partial for c in cells)


def test_rows_and_columns_run_down_and_right():
    wall = generate_wall(4, image_size=(960, 720), roll_deg=(8, 8))
    grid = find_grid(cv2.cvtColor(wall.image, cv2.COLOR_BGR2GRAY))
    cells = {(c.row, c.col): c.corners.mean(axis=0) for c in grid.cells()}
    for (r, c), centre in cells.items():
        if (r, c + 1) in cells:
            assert cells[(r, c + 1)][0] > centre[0]
        if (r + 1, c) in cells:
            assert cells[(r + 1, c)][1] > centre[1]


def test_no_grid_in_noise():
    rng = np.random.default_rng(0)
    noise = cv2.GaussianBlur(rng.integers(0, 255, (240, 320)).astype(np.uint8), (0, 0), 3)
    with pytest.raises(GridNotFound):
        find_grid(noise)


@pytest.mark.parametrize("shape", [(16, 17), (17, 16), (20, 24)])
def test_smallest_images_are_no_grid_not_a_crash(shape):
    # Profiles across a line a few pixels long have no "outer sixth" to take a tile
    # level from; that must end as GridNotFound, never an IndexError.
    rng = np.random.default_rng(1)
    with pytest.raises(GridNotFound):
        find_grid(rng.integers(0, 255, shape).astype(np.uint8))


def test_no_grid_in_one_direction_of_stripes():
    stripes = np.tile(((np.arange(320) % 40) < 4).astype(np.uint8) * 200, (240, 1))
    with pytest.raises(GridNotFound):
        find_grid(stripes)
