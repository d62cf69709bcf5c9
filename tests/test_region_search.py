"""Region searching (PAPERS.md 4): one pass covers the region, paths stay synchronised,
for the LOS baseline (region_search.toml) and the paper's adaptive sliding-mode law
(region_search_smc.toml)."""
import dataclasses

import numpy as np
import pytest

from mjauv.controllers.path_maneuvering import sat
from mjauv.coverage import Region, coverage_fraction
from mjauv.errors import MjauvError
from mjauv.scenario import load_scenario
from mjauv.simulation import Simulation, run


def _region_run(path):
    sc = load_scenario(path)
    cv = sc.coverage
    r = run(sc)
    assert r.passed, r.summary["expectations"]
    s = {k: v[:-1] for k, v in r.series.items()}   # the last row (final state) has no log
    region = Region(origin=cv.origin, length=cv.length, width=cv.width, yaw=cv.yaw)
    tracks = [s["position"][:, i, :2] for i in range(len(sc.vehicles))]
    fraction, grid = coverage_fraction(region, tracks, cv.swath_half_width)
    assert r.summary["metrics"]["coverage"] == fraction  # the summary's metric is this one
    assert r.coverage_grid.shape == grid.shape
    s_par = s["controller/path_parameter"]
    not_done = s_par.max(axis=1) < s_par.max() - 1.0     # before the paths end

    def window(t0):
        on = (s["t"] > t0) & not_done
        spread = s_par[on].max(axis=1) - s_par[on].min(axis=1)
        return (np.abs(s["controller/along_track_error"][on]).max(),
                np.abs(s["controller/cross_track_error"][on]).max(), spread.max())
    return fraction, window, s, not_done


def test_los_baseline_covers_the_region_in_one_pass():
    fraction, window, s, on = _region_run("scenarios/region_search.toml")
    assert fraction >= 0.99                              # the paper: covered in one trial
    along, cross, spread = window(150.0)                 # after the transit
    # a tenth of the 20 m lane spacing: the swaths (2R = lane spacing) still meet
    assert cross < 2.0
    # path parameters in step within half a lane spacing
    assert spread < 10.0
    # every speed estimate has converged to the commanded 1.4 m/s
    np.testing.assert_allclose(s["controller/path_speed"][(s["t"] > 150.0) & on], 1.4,
                               atol=1e-3)


def test_paper_law_covers_the_region_in_one_pass():
    fraction, window, s, on = _region_run("scenarios/region_search_smc.toml")
    assert fraction >= 0.99
    along, cross, spread_150 = window(150.0)
    assert cross < 2.0                                   # as for the baseline
    # the target is tied to the hull (k_x): within half a metre along the path
    assert along < 0.5
    # the last hull reaches its lane at ~150 s; the consensus then closes the gap, through
    # the hulls' 1.3-1.54 m/s speed band: in step within half a lane spacing from 400 s
    assert spread_150 > 20.0                             # (so the next check means something)
    assert window(400.0)[2] < 10.0
    np.testing.assert_allclose(s["controller/path_speed"][(s["t"] > 150.0) & on], 1.4,
                               atol=1e-3)
    # the adaptive estimates move (update laws (26)) and stay inside their projection box
    z = s["controller/zeta3_rr"]
    assert np.ptp(z) > 0.1 and z.min() >= 0.0 and z.max() <= 200.0


def test_saturation_function_is_the_papers_boundary_layer():
    assert sat(0.8, 0.5, 0.5) == 1.0 and sat(-0.8, 0.5, 0.5) == -1.0
    assert sat(0.25, 0.5, 0.5) == pytest.approx(0.5)     # |x|^sigma inside |x| <= rho
    assert sat(-0.04, 0.5, 0.5) == pytest.approx(-0.2)
    assert sat(0.0, 0.5, 0.5) == 0.0


@pytest.mark.parametrize("gain, value", [("sigma", 1.5), ("k1", 0.0), ("rho", -1.0)])
def test_bad_gains_are_one_line_errors(gain, value):
    sc = load_scenario("scenarios/region_search_smc.toml")
    g = {**sc.controller.gains, gain: value}
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, gains=g))
    with pytest.raises(MjauvError, match=gain) as info:
        Simulation(sc)
    assert "\n" not in str(info.value)
