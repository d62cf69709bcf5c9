"""Chen et al. (PAPERS.md 3): the distributed observer converges on the real hull."""
import numpy as np
import pytest

from mjauv.errors import MjauvError
from mjauv.scenario import load_scenario
from mjauv.simulation import run


@pytest.fixture(scope="module")
def smc():
    return run("scenarios/chen_smc.toml")


def test_every_follower_estimates_the_leader_and_tracks_its_slot(smc):
    r = smc
    s = r.series
    t = s["t"][:-1]                      # the last row holds the final state, no commands
    p_hat = np.stack([s[f"controller/leader_estimate_{a}"][:-1] for a in "xyz"], axis=-1)
    err = np.linalg.norm(p_hat - s["reference"][:-1, None, :], axis=-1)     # (K, 4)
    # the simulation's observer error is this, from the true (virtual) leader
    np.testing.assert_allclose(s["observer_error"][:-1], err)
    # auv1 hears the leader: its estimate locks on within seconds (paper: 0.8 s with
    # l2 = 26 for a 25 m/s leader; here l2 = 0.3 for 0.1 m/s)
    first = np.nonzero(err[:, 0] < 0.1)[0][0]
    assert t[first] < 5.0
    # every estimate converges and, chattering with the sgn term (l2 dt = 0.03 m a period)
    # over up to three delayed hops, stays within a quarter of a hull length: each
    # follower's convergence time, measured per vehicle in the summary, is at most 4 s
    # (the bound derived in chen_smc.toml)
    times = [r.summary["vehicles"][f"auv{i}"]["observer_settling_time"] for i in range(1, 5)]
    assert all(ts is not None and ts <= 4.0 for ts in times), times
    assert r.summary["metrics"]["observer_settling_time"] == max(times)
    assert err[t > 60.0].max() < 1.33 / 4
    assert r.passed, r.summary["expectations"]


def test_observer_expectations_need_a_band_and_a_leader(tmp_path):
    text = open("scenarios/chen_smc.toml").read()
    bad = tmp_path / "no_band.toml"
    bad.write_text(text.replace("observer_band = 0.33\n", ""))
    with pytest.raises(MjauvError, match="observer_settling_time.*observer_band"):
        load_scenario(bad)
    leaderless = tmp_path / "leaderless.toml"
    text = open("scenarios/yang2019_faults.toml").read()
    leaderless.write_text(text.replace("[expect]\n", "[expect]\nobserver_error_final = 0.3\n"))
    with pytest.raises(MjauvError, match="observer_error_final.*needs a \\[leader\\]"):
        load_scenario(leaderless)


def test_observer_metric_per_estimating_vehicle():
    """metrics.observer: vehicles without an estimate (NaN) are left out, the last row
    (no commands) too; settling is per vehicle, the fleet's the latest."""
    from mjauv import metrics
    t = np.arange(0.0, 10.05, 0.1)
    est = np.full((len(t), 3, 3), np.nan)
    est[:, 0] = [0.0, 0.0, 0.1]
    est[t < 2.0 - 1e-9, 0] = [1.0, 0.0, 0.0]
    est[:, 2] = [0.0, 0.05, 0.0]
    est[t < 3.0 - 1e-9, 2] = [0.0, 0.5, 0.0]
    est[-1] = np.nan
    truth = np.zeros((len(t), 3))
    ob = metrics.observer(t, est, truth, band=0.2)
    assert list(ob["estimating"]) == [0, 2]
    np.testing.assert_allclose(ob["observer_settling_times"], [2.0, 3.0])
    assert ob["observer_settling_time"] == pytest.approx(3.0)
    np.testing.assert_allclose(ob["observer_errors_final"], [0.1, 0.05])
    assert ob["observer_error_final"] == pytest.approx(0.1)
    assert np.isnan(ob["observer_error"][:, 1]).all()
    assert np.isnan(metrics.observer(t, est, truth, band=0.08)["observer_settling_time"])
    assert metrics.observer(t, np.full_like(est, np.nan), truth) == {}
