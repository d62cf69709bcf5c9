"""Chen et al.: distributed finite-time observer and sliding-mode tracking (PAPERS.md, 3).

Layer 1, each follower's estimate p_hat of the leader position (their eq. 9):

    p_hat' = -l1 sig^alpha(xi) - l2 sgn(xi),
    xi = sum_j a_ij (p_hat_i - p_hat_j) + b_i (p_hat_i - p_0),

with the neighbours' estimates and, where b_i = 1, the leader's position delivered by the
acoustic channel (message types "estimate" and "state"); integrated at the control rate.
Layer 2, sliding surface S = eps' + lambda sig^alpha1(eps), eps = p - p_hat (world), and
the control (eq. 18) with the vehicle's own model (Prestero coefficients, mjauv.reference;
the water velocity from the DVL):

    tau = M J^T [ -beta sig^alpha2(S) - gamma sgn(S) + p_hat''
                  - lambda alpha1 |eps|^(alpha1-1) o (p' - p_hat') ] + C v + D|v|v + g,

as a body force for the thrust allocator of remus100_hover, with the attitude held at a
fixed orientation by a separate PD moment (the paper fixes the attitude; roll stays
passive here, so the fixed roll is 0).  sgn is used as published; ``boundary_layer`` > 0
replaces it by sat(S / boundary_layer) (an option, recorded in the gains).  p_hat'' is
the finite difference of p_hat' over a control period.  Deviation, needed on real hulls:
eps = p - p_hat - offset, each follower tracking its slot (its scenario ``offset``, world
axes) rather than the leader's position itself, where four hulls would collide.
The observer's estimate is logged as ``leader_estimate_x/y/z`` (world ENU, m), from which
the simulation measures the observer's true error (docs/outputs.md).
"""
from __future__ import annotations

import math

import numpy as np

from mjauv import frames
from mjauv.controllers import Command, Controller, Observation, register
from mjauv.reference import ReferenceModel


def _sig(x, a):
    """sig^a(x) = sign(x) |x|^a, elementwise."""
    return np.sign(x) * np.abs(x) ** a


@register
class ChenSMC(Controller):
    name = "chen_smc"
    models = ("remus100_hover",)
    default_gains = {
        "alpha": 0.9, "alpha1": 0.95, "alpha2": 0.9,
        "l1": 2.0, "l2": 26.0,          # observer (paper, example 1)
        "lambda": 15.0, "beta": 15.0, "gamma": 0.5,   # per vehicle in the paper: override
        "leader_access": 0.0,           # b_i: 1 for followers that hear the leader
        "boundary_layer": 0.0,          # m/s; 0 = sgn as published
        "heading_deg": 15.0,            # the fixed heading (paper: psi = pi/12)
        "kp_attitude": 8.0, "kd_attitude": 16.0,
        "max_age": 2.0,                 # s: older neighbour estimates leave the sum
    }

    def __init__(self, vehicle, gains, scenario):
        super().__init__(vehicle, gains, scenario)
        self.model = ReferenceModel("remus100_hover")
        self.M = (self.model.MRB + self.model.MA)[:3, :3]
        self.dt = 1.0 / scenario.simulation.control_rate
        # the vehicle's slot relative to the leader, world axes: not in the paper (there every
        # follower converges to the leader's position, so real hulls would collide)
        self.offset = np.asarray(vehicle.offset, float)
        self.p_hat = None
        self.p_hat_dot = np.zeros(3)
        self.p_hat_ddot = np.zeros(3)
        self.neighbours = {}       # sender -> (send time, estimate)
        self.leader = None         # (send time, position)
        yaw = math.radians(self.gains["heading_deg"])
        c, s = math.cos(yaw), math.sin(yaw)
        self.R_target = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def broadcast(self, kind, obs):
        if kind == "estimate":
            return {"p_hat": None if self.p_hat is None else self.p_hat.copy(), "time": obs.t}
        return super().broadcast(kind, obs)

    def _observer(self, obs, inbox):
        g = self.gains
        for msg in inbox:
            if msg.sender == self.vehicle.leader_index and "position" in msg.payload:
                if self.leader is None or msg.send_time > self.leader[0]:
                    self.leader = (msg.send_time, np.asarray(msg.payload["position"], float))
            elif msg.kind == "estimate" and msg.payload.get("p_hat") is not None:
                old = self.neighbours.get(msg.sender)
                if old is None or msg.send_time > old[0]:
                    self.neighbours[msg.sender] = (msg.send_time,
                                                   np.asarray(msg.payload["p_hat"], float))
        if self.p_hat is None:               # start from the own position
            self.p_hat = np.array(obs.position, float)
        xi = np.zeros(3)
        for ts, pj in self.neighbours.values():
            if obs.t - ts <= g["max_age"]:
                xi += self.p_hat - pj
        if self.leader is not None and g["leader_access"] > 0 \
                and obs.t - self.leader[0] <= g["max_age"]:
            xi += g["leader_access"] * (self.p_hat - self.leader[1])
        rate = -g["l1"] * _sig(xi, g["alpha"]) - g["l2"] * np.sign(xi)
        self.p_hat_ddot = (rate - self.p_hat_dot) / self.dt
        self.p_hat_dot = rate
        self.p_hat = self.p_hat + rate * self.dt

    def __call__(self, obs: Observation, inbox) -> Command:
        g = self.gains
        self._observer(obs, inbox)
        R = frames.quat_to_mat(obs.quaternion)                    # FLU -> ENU
        v_body = obs.velocity_ground if obs.velocity_ground is not None else obs.velocity_water
        p_dot = R @ v_body
        eps = obs.position - self.p_hat - self.offset
        eps_dot = p_dot - self.p_hat_dot
        lam = g["lambda"]
        S = eps_dot + lam * _sig(eps, g["alpha1"])
        switch = (np.sign(S) if g["boundary_layer"] <= 0
                  else np.clip(S / g["boundary_layer"], -1.0, 1.0))
        abs_eps = np.maximum(np.abs(eps), 1e-3)
        a_world = (-g["beta"] * _sig(S, g["alpha2"]) - g["gamma"] * switch + self.p_hat_ddot
                   - lam * g["alpha1"] * abs_eps ** (g["alpha1"] - 1) * eps_dot)
        # body force: M J^T a + C v + D|v|v + g  (FRD; the model's passive force has the
        # opposite sign to the paper's C v + D|v|v + g)
        R_ned = frames.mujoco_to_ned_attitude(obs.quaternion)
        a_frd = R_ned.T @ frames.enu_to_ned(a_world)
        nu_r = np.concatenate([frames.flu_to_frd(obs.velocity_water),
                               frames.flu_to_frd(obs.angular_velocity)])
        passive = (self.model.hydro_force(nu_r, np.zeros(4), 0.0, np.zeros(4))
                   + self.model.restoring(R_ned))
        force_frd = self.M @ a_frd - passive[:3]
        # attitude held: geometric PD on the fixed orientation (roll passive)
        E = self.R_target.T @ R - R.T @ self.R_target
        e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])
        torque = -g["kp_attitude"] * e_R - g["kd_attitude"] * obs.angular_velocity
        torque[0] = 0.0
        wrench = np.concatenate([frames.frd_to_flu(force_frd), torque])
        estimate_error = (float(np.linalg.norm(self.p_hat - self.leader[1]))
                          if self.leader is not None else math.nan)
        return Command(wrench=wrench, log={
            "observer_error_to_last_leader_fix": estimate_error,
            "leader_estimate_x": float(self.p_hat[0]), "leader_estimate_y": float(self.p_hat[1]),
            "leader_estimate_z": float(self.p_hat[2]), "S_norm": float(np.linalg.norm(S))})
