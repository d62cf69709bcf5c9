"""LMI gain synthesis for yang2019_pch (mjauv.synthesis, mjauv synthesize)."""
from __future__ import annotations

import dataclasses
import json
import os
import sys

import numpy as np
import pytest

from mjauv import cli, synthesis
from mjauv.errors import MjauvError

pytest.importorskip("cvxpy")

HERE = os.path.dirname(os.path.abspath(__file__))
FAULTS = os.path.join(HERE, "..", "scenarios", "yang2019_faults.toml")
HULL_LENGTH = 1.33            # m, REMUS 100


@pytest.fixture(scope="module")
def lmi():
    return synthesis.FormationLMI()          # the paper's graph and sector, the hull


def test_paper_lemma2_as_printed_is_infeasible():
    rep = synthesis.paper_lemma2()
    assert not rep["feasible"]
    # the reason, independently of the solver: the (z~, phi1) block S has one positive
    # eigenvalue for d1 != d2 (det S = -(d2 - d1)^2 / 4)
    d1, d2 = rep["phi1_sector"]
    assert rep["block_determinant"] == pytest.approx(-(d2 - d1) ** 2 / 4)
    assert max(rep["block_eigenvalues"]) > 0


def test_paper_gain_certified_and_certificate_checks_out(lmi):
    cert = lmi.certify(synthesis.PAPER_GAIN, 1e-3)
    assert cert.feasible
    for dof in range(3):
        # rebuilt from P, psi, eta with numpy alone (not cvxpy's Omega)
        Om = lmi.omega(dof, synthesis.PAPER_GAIN, 1e-3, cert.P[dof], cert.psi[dof],
                       cert.eta[dof])
        assert np.linalg.eigvalsh(Om).max() < 0
        assert np.linalg.eigvalsh(cert.P[dof]).min() > 0
        assert np.all(cert.psi[dof] >= 0) and np.all(cert.eta[dof] >= 0)


def test_synthesised_gain_is_the_smallest_certifying_the_rate(lmi):
    rate = synthesis.DEFAULT_DECAY_RATE
    k = lmi.smallest_gain(rate)
    assert k is not None and lmi.certify(k, rate).feasible
    assert not lmi.certify(0.98 * k, rate).feasible
    # the decay rate the certificate promises holds on the linear loop with the sector's
    # extreme gains (every edge at s1, then every edge at s2)
    B = np.array(synthesis.PAPER_INCIDENCE, float)
    for m, r in zip(lmi.mass, lmi.damping, strict=True):
        for sigma in synthesis.PAPER_SECTOR:
            N, M = B.shape
            A = np.block([[-(r * np.eye(N) + k * B @ B.T) / m, -k * sigma * B / m],
                          [B.T, np.zeros((M, M))]])
            ev = np.linalg.eigvals(A)
            formation = ev[np.abs(ev + r / m) > 1e-9]     # the common mode is the hull's
            assert formation.real.max() <= -rate * 0.999


@pytest.mark.parametrize("sector", [(0.0, 0.8), (-0.1, 0.8)])
def test_sector_including_zero_is_not_certified(sector):
    lmi = synthesis.FormationLMI(sector=sector)
    assert not lmi.certify(synthesis.PAPER_GAIN, 0.0).feasible
    assert lmi.smallest_gain(1e-3) is None


def test_disconnected_graph_is_not_certified():
    B = [[-1, 0], [1, 0], [0, -1], [0, 1]]      # 1-2 and 3-4: two pieces
    assert not synthesis.connected(np.array(B))
    rep = synthesis.synthesize(B, check_gain=synthesis.PAPER_GAIN)
    assert rep["synthesized"] is None and not rep["check_gain"]["certified"]


def test_incidence_validation():
    with pytest.raises(MjauvError, match="column 0"):
        synthesis.incidence([[1, 0], [1, -1], [0, 1]])
    with pytest.raises(MjauvError, match="sector"):
        synthesis.FormationLMI(sector=(0.8, 0.1))


def test_cli_text_json_and_exit_codes(capsys):
    assert cli.main(["synthesize", "pch-formation", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["check_gain"]["certified"] and rep["synthesized"]["feasible"]
    assert max(rep["synthesized"]["omega_max_eig"]) < 0
    assert cli.main(["synthesize", "pch-formation", "--scenario", FAULTS]) == 0
    out = capsys.readouterr().out
    assert "synthesised k_w" in out and "CERTIFIED" in out
    # infeasible (sector with 0): reported, exit 1
    assert cli.main(["synthesize", "pch-formation", "--sector", "0", "0.8"]) == 1
    assert "INFEASIBLE" in capsys.readouterr().out
    # bad input: one line, exit 2
    assert cli.main(["synthesize", "pch-formation", "--incidence", "[[1, 1]]"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "incidence" in err


def test_missing_cvxpy_is_one_line_exit_2(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "cvxpy", None)     # import cvxpy -> ImportError
    assert cli.main(["synthesize", "pch-formation"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install mjauv[synth]" in err


def test_synthesised_gain_forms_the_square_in_simulation():
    """The gain synthesised for the faults scenario's own graph, sector and velocity, run
    on the hulls: the square forms to a quarter hull length."""
    from mjauv.scenario import load_scenario
    from mjauv.simulation import run
    sc = load_scenario(FAULTS)
    g = sc.controller.gains
    B = synthesis.incidence_from_edges(g["edges"], [v.name for v in sc.vehicles])
    mass, damping = synthesis.hull_planar(nu_r=g["nu_r"])
    k = synthesis.FormationLMI(B, (0.1, 0.8), mass, damping).smallest_gain(
        synthesis.DEFAULT_DECAY_RATE)
    assert k is not None
    sc = dataclasses.replace(sc, controller=dataclasses.replace(
        sc.controller, gains={**g, "k_w": k}))
    res = run(sc)                                   # 200 s
    fe = res.series["formation_error"]
    assert fe[0] > 2 * HULL_LENGTH                   # it starts far from the square
    assert res.summary["metrics"]["formation_error_final"] < HULL_LENGTH / 4
    assert res.summary["metrics"]["collisions"] == 0
