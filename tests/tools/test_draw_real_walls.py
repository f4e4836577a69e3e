"""tools/draw_real_walls.py on the committed fixtures and on a broken annotation."""

import importlib.util
import json
import shutil
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "data" / "real_walls"


def _tool():
    spec = importlib.util.spec_from_file_location("draw_real_walls", ROOT / "tools" / "draw_real_walls.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_draws_every_fixture(tmp_path):
    shutil.copytree(FIXTURES / "images", tmp_path / "images")
    shutil.copytree(FIXTURES / "truth", tmp_path / "truth")
    assert _tool().main([str(tmp_path)]) == 0
    stems = sorted(p.stem for p in (tmp_path / "truth").glob("*.json"))
    assert sorted(p.stem for p in (tmp_path / "check").glob("*.jpg")) == stems


def test_outline_is_drawn_on_the_cell_border(tmp_path):
    # A 2x2 block on a flat grey image: the drawing must change pixels on the block's border
    # and leave the cell centres alone.
    (tmp_path / "images").mkdir()
    (tmp_path / "truth").mkdir()
    cv2.imwrite(str(tmp_path / "images" / "w.png"), np.full((200, 200, 3), 128, np.uint8))
    truth = {"image": "w.png", "blocks": [{"quad": [[40, 40], [160, 40], [160, 160], [40, 160]], "rows": 2, "cols": 2, "cracked": [[0, 1]]}]}
    (tmp_path / "truth" / "w.json").write_text(json.dumps(truth))
    assert _tool().main([str(tmp_path)]) == 0
    out = cv2.imread(str(tmp_path / "check" / "w.jpg")).astype(int)
    assert np.abs(out[100, 40] - 128).sum() > 60  # on the left edge
    assert np.abs(out[70, 70] - 128).sum() < 30  # a cell centre stays grey
    b, g, r = out[40, 130]  # top edge of the cracked cell (0, 1): red
    assert r > g + 40 and r > b + 40


def test_unreadable_annotation_exits_3(tmp_path, capsys):
    (tmp_path / "images").mkdir()
    (tmp_path / "truth").mkdir()
    (tmp_path / "truth" / "bad.json").write_text("{oops")
    assert _tool().main([str(tmp_path)]) == 3
    assert "bad.json" in capsys.readouterr().err
