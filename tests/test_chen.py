"""Chen et al. (PAPERS.md 3): the distributed observer converges on the real hull."""
import numpy as np

from mjauv.simulation import run


def test_every_follower_estimates_the_leader_and_tracks_its_slot():
    r = run("scenarios/chen_smc.toml")
    s = r.series
    t = s["t"][:-1]                      # the last row holds the final state, no commands
    p_hat = np.stack([s[f"controller/p_hat_{a}"][:-1] for a in "xyz"], axis=-1)
    err = np.linalg.norm(p_hat - s["reference"][:-1, None, :], axis=-1)     # (K, 4)
    # auv1 hears the leader: its estimate locks on within seconds (paper: 0.8 s with
    # l2 = 26 for a 25 m/s leader; here l2 = 0.3 for 0.1 m/s)
    first = np.nonzero(err[:, 0] < 0.1)[0][0]
    assert t[first] < 5.0
    # every estimate converges (within 0.3 m after about 2.5 s) and, chattering with the
    # sgn term (l2 dt = 0.03 m a period) over up to three delayed hops, stays within a
    # quarter of a hull length after the first minute
    assert err[t > 60.0].max() < 1.33 / 4
    assert r.passed, r.summary["expectations"]
