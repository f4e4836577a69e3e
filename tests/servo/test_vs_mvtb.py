"""Against Corke's machinevision-toolbox-python where the laws coincide (skipped without it;
`pip install machinevision-toolbox-python` to run). See bench/servo_vs_mvtb.py for why the
two coincide and how its gains and tolerances map onto ours."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("machinevisiontoolbox")

spec = importlib.util.spec_from_file_location(
    "servo_vs_mvtb", Path(__file__).resolve().parents[2] / "bench" / "servo_vs_mvtb.py")
cmp = importlib.util.module_from_spec(spec)
sys.modules["servo_vs_mvtb"] = cmp
spec.loader.exec_module(cmp)


@pytest.mark.parametrize("law", ["ibvs", "pbvs"])
@pytest.mark.parametrize("scenario", ["shift", "tilt+roll"])
def test_same_iterations_and_first_displacement(law, scenario):
    t, tu = cmp.SCENARIOS[scenario]
    c_T_o = cmp.pose_from_translation_theta_u(t, np.radians(tu))
    n_ours, d_ours, ok = cmp.ours(law, c_T_o)
    n_tb, d_tb, _ = cmp.toolbox(law, c_T_o)
    assert ok and n_ours == n_tb
    # the toolbox applies the translation exactly as ours (and, for PBVS, the rotation);
    # its IBVS rotation is trnorm(I + [ω]×), off by O(|ω|³)
    np.testing.assert_allclose(d_ours[:3], d_tb[:3], atol=1e-9)
    if law == "pbvs":
        np.testing.assert_allclose(d_ours[3:], d_tb[3:], atol=1e-9)
