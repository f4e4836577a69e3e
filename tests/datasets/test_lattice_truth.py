import json

import numpy as np
import pytest

from eyehand.datasets.lattice_truth import TruthError, load_truth, parse_truth, scaled


def _axis_block(**extra):
    # 4 columns of 50 px, 3 rows of 40 px, from (10, 20): corners at hand-computed points.
    return {"quad": [[10, 20], [210, 20], [210, 140], [10, 140]], "rows": 3, "cols": 4, **extra}


def test_stack_cells_are_the_quads_subdivision():
    t = parse_truth({"blocks": [_axis_block(cracked=[[1, 2]], ambiguous=[[0, 0]])]})
    cells = {(c.row, c.col): c for c in t.cells()}
    assert len(cells) == 12
    np.testing.assert_allclose(cells[(1, 2)].corners, [[110, 60], [160, 60], [160, 100], [110, 100]], atol=1e-9)
    assert cells[(1, 2)].label == "cracked" and cells[(0, 0)].label == "ambiguous" and cells[(2, 3)].label == "sound"
    assert cells[(0, 0)].side_px == pytest.approx(40.0)


@pytest.mark.parametrize("bond, per_row", [("half", [4, 3, 4]), ("third", [4, 3, 3])])
def test_running_bond_keeps_only_whole_cells(bond, per_row):
    # Row r is shifted by (r s) mod 1 tile: half -> 0, 1/2, 0; third -> 0, 1/3, 2/3. A shifted
    # row of 4 tile widths holds 3 whole tiles.
    t = parse_truth({"blocks": [_axis_block(bond=bond)]})
    rows = [sum(c.row == r for c in t.cells()) for r in range(3)]
    assert rows == per_row
    first = min((c for c in t.cells() if c.row == 1), key=lambda c: c.col)
    shift = 0.5 if bond == "half" else 1 / 3
    assert first.corners[0, 0] == pytest.approx(10 + 50 * shift)


def test_perspective_quad_maps_its_corners():
    quad = [[100, 50], [400, 80], [380, 300], [90, 260]]
    t = parse_truth({"blocks": [{"quad": quad, "rows": 2, "cols": 3}]})
    cells = {(c.row, c.col): c for c in t.cells()}
    np.testing.assert_allclose(cells[(0, 0)].corners[0], quad[0], atol=1e-6)
    np.testing.assert_allclose(cells[(0, 2)].corners[1], quad[1], atol=1e-6)
    np.testing.assert_allclose(cells[(1, 2)].corners[2], quad[2], atol=1e-6)
    np.testing.assert_allclose(cells[(1, 0)].corners[3], quad[3], atol=1e-6)


def test_scaled_keeps_pixel_centres():
    d = {"blocks": [_axis_block()], "image_size": [400, 300]}
    half = parse_truth(scaled(d, 0.5))
    # (x + 0.5) * 0.5 - 0.5
    np.testing.assert_allclose(half.blocks[0].quad[0], [4.75, 9.75])
    assert half.image_size == (200, 150)


@pytest.mark.parametrize("bad, words", [
    ({"blocks": [{"quad": [[0, 0]], "rows": 1, "cols": 1}]}, "quad must be 4"),
    ({"blocks": [{"quad": [[0, 0]] * 4, "rows": 0, "cols": 1}]}, "at least 1"),
    ({"blocks": [_axis_block(bond="flemish")]}, "bond must be"),
    ({"tiles": []}, "'blocks' list"),
])
def test_bad_annotations_name_the_problem(bad, words):
    with pytest.raises(TruthError, match=words):
        parse_truth(bad, "x.json")


def test_load_truth_names_the_file(tmp_path):
    p = tmp_path / "w.json"
    p.write_text("{not json")
    with pytest.raises(TruthError, match="w.json"):
        load_truth(p)
    p.write_text(json.dumps({"blocks": [], "tags": ["no_tiles"]}))
    assert load_truth(p).cells() == [] and load_truth(p).tags == ("no_tiles",)


def test_ignore_polygons():
    t = parse_truth({"blocks": [], "ignore": [[[0, 0], [10, 0], [10, 10], [0, 10]]]})
    assert t.in_ignore((5, 5)) and not t.in_ignore((15, 5))
