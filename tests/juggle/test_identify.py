import numpy as np
import pytest

from eyehand.juggle.config import default_pan, default_tilt
from eyehand.juggle.identify import fit_current_line, identify_axis


@pytest.mark.parametrize("make", [default_tilt, default_pan])
def test_identification_within_5_percent_of_truth(make):
    cfg = make()
    ident = identify_axis(cfg, torques=np.arange(0.015, 0.1, 0.01))
    for key, err in ident.errors().items():
        assert abs(err) < 0.05, (key, err)
    reasons = {r.reason for r in ident.runs}
    # both of the report's discard rules must actually have fired
    assert {"stiction", "saturated", "kept"} <= reasons
    for r in ident.runs:
        if r.reason == "saturated":
            assert abs(r.steady_velocity) == pytest.approx(cfg.max_speed, rel=0.03)


def test_current_line_recovers_negative_slope():
    cfg = default_pan()
    slope, intercept = fit_current_line(cfg, ammeter_noise=0.0)
    true_slope = cfg.amp_gain * cfg.volts_per_code
    assert slope < 0
    assert slope == pytest.approx(true_slope, rel=1e-9)
    assert intercept == pytest.approx(cfg.amp_offset - true_slope * cfg.code_zero, rel=1e-9)
