"""Every bundled scenario file loads and meets its own [expect] table.

Files of at most ``FULL_RUN_LIMIT`` simulated seconds run in full (settling times and
final errors need the whole run); longer ones run ``SHORT_RUN`` seconds and must only
stay finite and collision-free.  Contacts are failures except in a file whose
expectations record them (``collisions_min``, the ``*_paper`` files).  New files in
scenarios/ are picked up automatically.
"""
import dataclasses
from pathlib import Path

import mujoco
import pytest

from mjauv.scenario import load_scenario
from mjauv.simulation import Simulation

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.toml"))
FULL_RUN_LIMIT = 300.0    # s
SHORT_RUN = 60.0          # s
UNSTABLE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
            mujoco.mjtWarning.mjWARN_BADQPOS)


def test_there_are_scenarios():
    assert SCENARIOS


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENARIOS, ids=[p.name for p in SCENARIOS])
def test_scenario_meets_its_expectations(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                   # MuJoCo's log file, if any, lands here
    scenario = load_scenario(path)
    full = scenario.simulation.duration <= FULL_RUN_LIMIT
    if not full:
        scenario = dataclasses.replace(scenario, simulation=dataclasses.replace(
            scenario.simulation, duration=SHORT_RUN))
    sim = Simulation(scenario)
    result = sim.run()
    # MuJoCo resets the data on a NaN instead of keeping it: look at its warnings too
    warnings = {mujoco.mjtWarning(w).name: int(sim.data.warning[w].number) for w in UNSTABLE}
    assert not any(warnings.values()), f"physics unstable: {warnings}"
    assert not result.diverged, result.summary.get("diverged")
    collisions = [e for e in result.summary["events"] if e["event"].startswith("collision")]
    if scenario.expect.collisions_min is None:    # only a file that records contacts has them
        assert not collisions, collisions
    period = 1.0 / scenario.simulation.control_rate
    assert abs(result.summary["duration"] - scenario.simulation.duration) <= period
    if full:
        failed = {k: e for k, e in result.summary["expectations"].items() if not e["passed"]}
        assert result.passed and not failed, failed
