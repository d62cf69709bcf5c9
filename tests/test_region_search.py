"""Region searching (PAPERS.md 4): one pass covers the region, paths stay synchronised."""
import numpy as np

from mjauv.coverage import Region, coverage_fraction
from mjauv.scenario import load_scenario
from mjauv.simulation import run


def test_three_hulls_cover_the_region_in_one_pass():
    sc = load_scenario("scenarios/region_search.toml")
    cv = sc.coverage
    r = run(sc)
    assert r.passed, r.summary["expectations"]
    s = {k: v[:-1] for k, v in r.series.items()}   # the last row (final state) has no log
    t = s["t"]
    region = Region(origin=cv.origin, length=cv.length, width=cv.width, yaw=cv.yaw)
    tracks = [s["position"][:, i, :2] for i in range(len(sc.vehicles))]
    fraction, grid = coverage_fraction(region, tracks, cv.swath_half_width)
    assert fraction >= 0.99                              # the paper: covered in one trial
    assert r.summary["metrics"]["coverage"] == fraction  # the summary's metric is this one
    assert r.coverage_grid.shape == grid.shape
    s_par = s["controller/path_parameter"]
    on_path = (t > 150.0) & (s_par.max(axis=1) < s_par.max() - 1.0)   # after the transit
    cross = np.abs(s["controller/cross_track_error"][on_path])
    # a tenth of the 20 m lane spacing: the swaths (2R = lane spacing) still meet
    assert cross.max() < 2.0
    spread = s_par[on_path].max(axis=1) - s_par[on_path].min(axis=1)
    # path parameters in step within half a lane spacing
    assert spread.max() < 10.0
    # every speed estimate has converged to the commanded 1.4 m/s
    np.testing.assert_allclose(s["controller/path_speed"][on_path], 1.4, atol=1e-3)
