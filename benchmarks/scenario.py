"""Real-time factor of the demo scenario with 5, 20 and 100 vehicles.

Usage: python benchmarks/scenario.py [--json] [--quick]

The bundled demo (scenarios/demo_leader_follower.toml: leader-follower LOS formation on
remus100 hulls, cross current, lossy delayed acoustic link) is widened to N vehicles: the
leader plus N-1 followers in rows of four slots, 12 m apart, behind it.  Each case runs
100 s of simulated time, once without and once with the Rerun recording, and prints:

* ``rtf``: simulated seconds per wall second without recording (model build excluded);
* ``rtf_recorded``: the same including writing the .rrd, and ``recording_cost`` the
  extra wall time of recording relative to the run;
* ``us_per_vehicle_second``: wall microseconds per vehicle per simulated second, which
  should stay roughly flat as N grows (no quadratic neighbour search or channel).

The 5-vehicle case runs a second time with ``integrator = "Euler"`` (the demo ships RK4,
as DESIGN.md asks): physics is then about a quarter of the cost, so the ratio shows how
much of the wall time is MuJoCo and how much the Python control loop.

A measurement, not a test: targets are reported as met or not; exit code 0.
"""
import argparse
import json
import os
import tempfile
import time
import tomllib

import mjauv  # noqa: F401
from mjauv.recording import write_run
from mjauv.scenario import scenario_from_dict
from mjauv.simulation import Simulation

DEMO = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scenarios",
                    "demo_leader_follower.toml")
TARGETS = {"rtf_5_min": 300.0, "recording_cost_max": 0.20}


def fleet_scenario(n, duration, integrator=None):
    with open(DEMO, "rb") as f:
        data = tomllib.load(f)
    if integrator is not None:
        data["simulation"]["integrator"] = integrator
    leader = dict(data["vehicles"][0])
    vehicles = [leader]
    for k in range(n - 1):
        row, col = divmod(k, 4)
        dx, dy = -12.0 * (row + 1), 12.0 * (col - 1.5)
        vehicles.append({"name": f"f{k}", "role": "follower", "position": [dx + 2.0, dy - 1.0,
                                                                           -8.0],
                         "speed": 1.4, "rpm": 1390, "offset": [dx, dy, 0.0]})
    data["vehicles"] = vehicles
    data["simulation"]["duration"] = duration
    data["communication"]["range"] = 2000.0
    data["expect"] = {}
    return scenario_from_dict(data, path=DEMO)


def measure(n, duration, integrator=None):
    sc = fleet_scenario(n, duration, integrator)
    sim = Simulation(sc)
    t0 = time.perf_counter()
    result = sim.run()
    run_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t1 = time.perf_counter()
        write_run(result, sc, os.path.join(tmp, "run.rrd"))
        rec_s = time.perf_counter() - t1
    sim_s = result.summary["duration"]
    return {"rtf": sim_s / run_s, "rtf_recorded": sim_s / (run_s + rec_s),
            "recording_cost": rec_s / run_s,
            "us_per_vehicle_second": 1e6 * run_s / (n * sim_s),
            "formation_error_final": result.summary["metrics"].get("formation_error_final")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--quick", action="store_true", help="10 s runs (smoke test)")
    args = ap.parse_args()
    duration = 10.0 if args.quick else 100.0
    cases = {str(n): measure(n, duration) for n in (5, 20, 100)}
    # the same 5 vehicles with MuJoCo's semi-implicit Euler instead of the demo's RK4
    # (an opt-in trade: a quarter of the physics cost, first-order accuracy)
    euler = measure(5, duration, "Euler")
    met = {"rtf_5_min": cases["5"]["rtf"] >= TARGETS["rtf_5_min"],
           "recording_cost_max": all(c["recording_cost"] <= TARGETS["recording_cost_max"]
                                     for c in cases.values())}
    out = {"duration": duration, "vehicles": cases, "vehicles_5_euler": euler,
           "targets": TARGETS, "met": met}
    if args.json:
        print(json.dumps(out))
        return
    print(f"demo scenario, {duration:g} s simulated")
    print(f"{'vehicles':>8} {'rtf':>8} {'rtf+rec':>8} {'rec cost':>9} {'us/veh/s':>9}")
    for n, c in cases.items():
        print(f"{n:>8} {c['rtf']:8.1f} {c['rtf_recorded']:8.1f} {c['recording_cost']:9.2f} "
              f"{c['us_per_vehicle_second']:9.0f}")
    print(f"{'5 Euler':>8} {euler['rtf']:8.1f} {euler['rtf_recorded']:8.1f} "
          f"{euler['recording_cost']:9.2f} {euler['us_per_vehicle_second']:9.0f}")
    for k, v in met.items():
        print(f"target {k} = {TARGETS[k]}: {'met' if v else 'NOT met'} (RK4, as shipped)")


if __name__ == "__main__":
    main()
