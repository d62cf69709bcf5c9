"""Region searching (PAPERS.md 4): one pass covers the region, paths stay synchronised."""
import math

import numpy as np

from mjauv.coverage import Region, coverage_fraction
from mjauv.scenario import load_scenario
from mjauv.simulation import run


def test_three_hulls_cover_the_region_in_one_pass():
    sc = load_scenario("scenarios/region_search.toml")
    g = sc.controller.gains
    r = run(sc)
    assert r.passed, r.summary["expectations"]
    s = {k: v[:-1] for k, v in r.series.items()}   # the last row (final state) has no log
    t = s["t"]
    region = Region(origin=tuple(g["origin"]), length=g["length"], width=g["width"],
                    yaw=math.radians(g["yaw_deg"]))
    tracks = [s["position"][:, i, :2] for i in range(len(sc.vehicles))]
    fraction, _ = coverage_fraction(region, tracks, g["swath_half_width"])
    assert fraction >= 0.99                              # the paper: covered in one trial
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
