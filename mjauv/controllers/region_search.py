"""Region searching by cooperative path following on remus100 (after Chen et al. 2021).

Each vehicle follows its own boustrophedon path (mjauv.coverage.plan_boustrophedon over
the scenario's [coverage] region, or the region in the gains), parametrised by arc
length; a virtual target moves along it at

    s' = max(0, v_s - c e + k_x x_e),   e = sum_j (s_i - s_j),

with x_e the vehicle's along-track error (so the target waits for a lagging hull) and e
the path-parameter disagreement with the neighbours heard over the acoustic channel
(message type "sync", dead-reckoned to now): the paper's consensus synchronisation.
v_s is the path speed: the vehicle with ``knows_speed = 1`` holds the commanded speed,
the others run the distributed speed observer v_s' = -k_v sum_j (v_s,i - v_s,j).
Guidance in the path frame is line of sight, psi_d = psi_path - atan(y_e / delta), and
the surge command is v_s minus ``k_along`` times the along-track error.

Inner loop: mjauv's speed, heading and depth autopilots, NOT the paper's adaptive
sliding-mode surge and yaw laws (not implemented yet): this controller is the
guidance, synchronisation and observer layer of the paper on a conventional autopilot.
"""
from __future__ import annotations

import math

import numpy as np

from mjauv.autopilot import DepthAutopilot, HeadingAutopilot, clamp
from mjauv.controllers import Command, Controller, Observation, register
from mjauv.coverage import plan_boustrophedon
from mjauv.frames import quat_to_mat
from mjauv.vehicles import SENSOR_SITES


@register
class RegionSearchLOS(Controller):
    name = "region_search_los"
    default_gains = {
        "origin": [0.0, 0.0],           # region corner (m, ENU)
        "length": 300.0,                # m along yaw
        "width": 180.0,                 # m across (to the left)
        "yaw_deg": 0.0,
        "swath_half_width": 10.0,       # m, R
        "min_turn_radius": 8.0,         # m: the hull turns on 6 m at 13.6 deg rudder
        "depth": 10.0,                  # m
        "path_speed": 1.4,              # m/s, known to the vehicle with knows_speed = 1
        "knows_speed": 0.0,
        "c_sync": 0.05,                 # 1/s, path-parameter consensus
        "k_v": 0.5,                     # 1/s, speed observer
        "k_x": 0.2,                     # 1/s, target waits for the hull
        "lookahead": 8.0,               # m, LOS delta
        "k_along": 0.05,                # 1/s
        "speed_min": 1.3, "speed_max": 1.54,
        "rpm_per_speed": 993.4, "k_speed": 600.0, "ki_speed": 60.0,
        "max_age": 10.0,
    }

    def __init__(self, vehicle, gains, scenario):
        super().__init__(vehicle, gains, scenario)
        g = self.gains
        cv = scenario.coverage
        if cv is not None:                 # the scenario's [coverage] region, else the gains
            region = (cv.origin, cv.length, cv.width, cv.swath_half_width, cv.yaw)
        else:
            region = (g["origin"], g["length"], g["width"], g["swath_half_width"],
                      math.radians(g["yaw_deg"]))
        origin, length, width, swath, yaw = region
        paths = plan_boustrophedon(origin, length, width, swath, len(scenario.vehicles),
                                   g["min_turn_radius"], yaw=yaw)
        self.path = paths[vehicle.index]
        self.dt = 1.0 / scenario.simulation.control_rate
        self.s = 0.0                          # arc length of the virtual target (m)
        self.v_s = g["path_speed"] if g["knows_speed"] else 0.0
        self.neighbours = {}                  # sender -> (send time, s, v_s)
        self.depth_ap, self.heading_ap = DepthAutopilot(), HeadingAutopilot()
        self.speed_integral = 0.0
        self._depth_lever = np.array(SENSOR_SITES["depth"])

    def broadcast(self, kind, obs):
        if kind == "sync":
            return {"s": self.s, "v_s": self.v_s, "time": obs.t}
        return super().broadcast(kind, obs)

    def __call__(self, obs: Observation, inbox) -> Command:
        g, t = self.gains, obs.t
        for msg in inbox:
            if msg.kind == "sync" and (msg.sender not in self.neighbours
                                       or msg.send_time > self.neighbours[msg.sender][0]):
                self.neighbours[msg.sender] = (msg.send_time, msg.payload["s"],
                                               msg.payload["v_s"])
        heard = [(s + v * (t - ts), v) for ts, s, v in self.neighbours.values()
                 if t - ts <= g["max_age"]]
        e = sum(self.s - s_j for s_j, _ in heard)
        if not g["knows_speed"]:
            self.v_s += -g["k_v"] * sum(self.v_s - v_j for _, v_j in heard) * self.dt
        p = obs.position[:2]
        along, cross = (float(x) for x in self.path.errors(p, self.s))
        rate = max(0.0, self.v_s - g["c_sync"] * e + g["k_x"] * along)
        self.s = min(self.s + rate * self.dt, self.path.length)
        path_yaw = float(self.path.heading(self.s))
        yaw_cmd = path_yaw - math.atan2(cross, g["lookahead"])
        u = float(obs.velocity_water[0])
        speed_cmd = clamp(self.v_s - g["k_along"] * along, g["speed_min"], g["speed_max"])
        err = speed_cmd - u
        self.speed_integral = clamp(self.speed_integral + err * self.dt, -5.0, 5.0)
        rpm = (g["rpm_per_speed"] * speed_cmd + g["k_speed"] * err
               + g["ki_speed"] * self.speed_integral)
        roll, pitch, heading = (float(x) for x in obs.rpy_ned)
        w = obs.angular_velocity.tolist()
        depth = obs.depth + float(quat_to_mat(obs.quaternion)[2] @ self._depth_lever)
        rudder = self.heading_ap(math.pi / 2 - yaw_cmd, heading, -w[2], self.dt)
        stern = self.depth_ap(g["depth"], depth, pitch, -w[1], self.dt)
        return Command(rpm=rpm, rudder=rudder, stern_plane=stern,
                       log={"path_parameter": self.s, "path_speed": self.v_s,
                            "along_track_error": along, "cross_track_error": cross})
