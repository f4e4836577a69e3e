"""Gallery drawing and markdown tables of a lattice evaluation."""

import numpy as np

from eyehand.datasets.lattice_truth import parse_truth
from eyehand.evaluate.lattice import score_photo, summarize_scores
from eyehand.evaluate.lattice_report import MATCHED, TRUTH_COLOURS, UNMATCHED, draw_photo, markdown_tables, photo_row

TRUTH = {"blocks": [{"quad": [[20, 20], [120, 20], [120, 120], [20, 120]], "rows": 1, "cols": 1,
                     "cracked": [[0, 0]]}]}


def _row(prediction):
    truth = parse_truth(TRUTH)
    return truth, {"stem": "p", "prediction": prediction, "score": score_photo(truth, prediction, "p").to_dict()}


def _has(image, colour):
    return bool(np.all(image == np.array(colour, np.uint8), axis=-1).any())


def test_matched_tile_blue_replace_crossed_truth_red():
    face = [[23, 23], [117, 23], [117, 117], [23, 117]]
    truth, row = _row({"status": "ok", "layout": "wall",
                       "tiles": [{"corners": face, "partial": False, "decision": "replace"}]})
    out = draw_photo(np.full((800, 1000), 128, np.uint8), truth, row)  # drawn at its own size
    assert out.shape == (800, 1000, 3)
    assert _has(out, MATCHED) and not _has(out, UNMATCHED) and _has(out, TRUTH_COLOURS["cracked"])
    # The cross: the tile's centre lies on both diagonals.
    assert tuple(out[70, 70]) == MATCHED


def test_single_tile_replace_crosses_the_photo_in_magenta():
    whole = [[-0.5, -0.5], [199.5, -0.5], [199.5, 159.5], [-0.5, 159.5]]
    truth, row = _row({"status": "ok", "layout": "single",
                       "tiles": [{"corners": whole, "partial": False, "decision": "replace"}]})
    out = draw_photo(np.full((160, 200, 3), 128, np.uint8), truth, row)
    assert out.shape == (640, 800, 3)  # small photos are drawn at 800 px long
    assert tuple(out[639, 799]) == UNMATCHED  # the diagonal ends in the corner


def test_markdown_tables_have_one_line_per_photo():
    truth, row = _row({"status": "no_grid", "layout": None, "tiles": []})
    summary = {**summarize_scores([score_photo(truth, row["prediction"], "p")]),
               "photos": [photo_row(row)], "not_scored": [], "dataset": {"problems": []}, "n_evaluated": 1}
    md = markdown_tables(summary)
    assert "| p |  | no_grid | 1 | 0 | 0 | 0 | 0 | 0/1 | 0/0 | 0/0 | 0 |  |" in md
    assert "cracked-tile recall | 0.000 (0 of 1)" in md
