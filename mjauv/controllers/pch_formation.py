"""Yang, Yu & Yan (2019): port-Hamiltonian formation under communication faults.

Each vehicle is a fully actuated 3-DOF port-Hamiltonian system in q = (x, y, psi) (world
ENU position, ENU yaw) with momentum p = M nu; formation by virtual spring-dampers on the
edges of an undirected graph with incidence matrix B (their eq. 13-14):

    tau_i = -k_w sum_k B_ik phi_k(z~_k) - k_w d_z sum_k B_ik (e_head(k) - e_tail(k)) + tau_ff,

with z_k = q_head - q_tail the relative position over edge k, z~_k = z_k - z_k^r its error
against the desired edge ``z^r``, e = nu - nu_r the velocity error against the desired
body velocity nu_r = (u_r, v_r, r_r), and tau_ff the feed-forward of the desired momentum
(the force that keeps the hull at nu_r against its own drag, from the vehicle's Prestero
model, mjauv.reference).  The damping term is R_v dH/dp_e with R_v = k_w (B D_z B^T) x I,
D_z = d_z I (a choice: the paper leaves D_z open).

Communication faults: each relative measurement over edge k passes through an unknown
gain in the sector [sigma1, sigma2], phi_k(z~) = sigma_k z~.  The acoustic channel draws
sigma per directed link (scenario: ``[[communication.messages]] fault = {gain = [s1, s2],
fields = ["fault_probe"]}``): a neighbour's message carries ``fault_probe = 1`` and
arrives scaled by sigma, which the law applies to z~ of that edge.

Neighbour states are dead-reckoned from their send time to now with their velocity.
Depth and pitch are held by a separate PD law (the paper's model is planar); roll is
passive.  The gain k_w is the paper's LMI solution for its case (11.9577).
"""
from __future__ import annotations

import math

import numpy as np

from mjauv import frames
from mjauv.controllers import Command, Controller, Observation, register
from mjauv.errors import MjauvError
from mjauv.reference import ReferenceModel


def _yaw(R):
    return math.atan2(R[1, 0], R[0, 0])


@register
class PCHFormation(Controller):
    name = "yang2019_pch"
    models = ("remus100_hover",)
    default_gains = {
        "k_w": 11.9577,                 # paper, LMI solution for faults in [0.1, 0.8]
        "d_z": 1.0,                     # edge damping D_z = d_z I (choice)
        "edges": [],                    # [[tail, head, zx, zy], ...]: B's columns, z^r (m)
        "nu_r": [0.1, 0.2, 0.0],        # desired body velocity u, v (m/s), r (rad/s)
        "depth": 10.0,                  # m, held by the PD law below
        "kp_depth": 16.0, "kd_depth": 60.0, "ki_depth": 2.0,
        "kp_pitch": 8.0, "kd_pitch": 16.0,
        "max_age": 5.0,                 # s: older neighbour states leave the sums
    }

    def __init__(self, vehicle, gains, scenario):
        super().__init__(vehicle, gains, scenario)
        self.model = ReferenceModel("remus100_hover")
        self.dt = 1.0 / scenario.simulation.control_rate
        index = {name: i for i, name in enumerate(vehicle.names)}
        self.edges = []                  # (sign B_ik, neighbour index, z^r as seen from i)
        for e, edge in enumerate(self.gains["edges"]):
            try:
                tail, head, zx, zy = edge
                t_i, h_i = index[tail], index[head]
            except (ValueError, KeyError, TypeError):
                raise MjauvError(f"controller.gains.edges[{e}] must be [tail, head, zx, zy] "
                                 f"with vehicle names, got {edge!r}") from None
            zr = np.array([float(zx), float(zy), 0.0])
            if vehicle.index == t_i:
                self.edges.append((-1.0, h_i, zr))
            elif vehicle.index == h_i:
                self.edges.append((+1.0, t_i, zr))
        self.nu_r = np.asarray(self.gains["nu_r"], float)
        self.neighbours = {}             # index -> (send time, payload, fault gain)
        self.depth_integral = 0.0

    def broadcast(self, kind, obs):
        R = frames.quat_to_mat(obs.quaternion)
        v_body = obs.velocity_ground if obs.velocity_ground is not None else obs.velocity_water
        return {"position": obs.position.copy(), "yaw": _yaw(R), "velocity": R @ v_body,
                "nu": np.array([v_body[0], v_body[1], obs.angular_velocity[2]]),
                "fault_probe": 1.0, "time": obs.t}

    def __call__(self, obs: Observation, inbox) -> Command:
        g, t = self.gains, obs.t
        for msg in inbox:
            if "nu" in msg.payload and (msg.sender not in self.neighbours
                                        or msg.send_time > self.neighbours[msg.sender][0]):
                self.neighbours[msg.sender] = (msg.send_time, msg.payload,
                                               float(msg.payload["fault_probe"]))
        R = frames.quat_to_mat(obs.quaternion)
        v_body = obs.velocity_ground if obs.velocity_ground is not None else obs.velocity_water
        q_i = np.array([obs.position[0], obs.position[1], _yaw(R)])
        nu_i = np.array([v_body[0], v_body[1], obs.angular_velocity[2]])
        e_i = nu_i - self.nu_r
        spring, damping = np.zeros(3), np.zeros(3)
        for sign, j, zr in self.edges:
            if j not in self.neighbours or t - self.neighbours[j][0] > g["max_age"]:
                continue
            ts, pay, sigma = self.neighbours[j]
            age = t - ts
            p_j = np.asarray(pay["position"], float) + np.asarray(pay["velocity"]) * age
            q_j = np.array([p_j[0], p_j[1], pay["yaw"] + pay["nu"][2] * age])
            # z = q_head - q_tail; seen from i: head -> z = q_i - q_j, tail -> z = q_j - q_i
            z = (q_i - q_j) if sign > 0 else (q_j - q_i)
            z[2] = (z[2] + math.pi) % (2 * math.pi) - math.pi
            spring += sign * sigma * (z - zr)                         # B_ik phi_k(z~_k)
            e_j = np.asarray(pay["nu"], float) - self.nu_r
            damping += sign * ((e_i - e_j) if sign > 0 else (e_j - e_i))
        # spring in world x, y (and yaw); damping on body velocity errors (the PCH p_e)
        f_world = -g["k_w"] * spring
        f_body_xy = (R.T @ np.array([f_world[0], f_world[1], 0.0]))[:2]
        f_damp = -g["k_w"] * g["d_z"] * damping
        tau_ff = self._feed_forward(obs)
        force = np.zeros(3)
        force[:2] = f_body_xy + f_damp[:2] + tau_ff[:2]
        yaw_torque = f_world[2] + f_damp[2] + tau_ff[2]
        # depth and pitch held (the paper's vehicle is planar)
        e_z = -g["depth"] - obs.position[2]
        self.depth_integral = float(np.clip(self.depth_integral + e_z * self.dt, -10.0, 10.0))
        f_up_world = (g["kp_depth"] * e_z - g["kd_depth"] * (R @ v_body)[2]
                      + g["ki_depth"] * self.depth_integral)
        force += R.T @ np.array([0.0, 0.0, f_up_world])
        pitch = float(obs.rpy_ned[1])                # Fossen: + nose up = FLU -y rotation
        m_y = g["kp_pitch"] * pitch - g["kd_pitch"] * obs.angular_velocity[1]
        wrench = np.array([force[0], force[1], force[2], 0.0, m_y, yaw_torque])
        return Command(wrench=wrench, log={"spring_norm": float(np.linalg.norm(spring))})

    def _feed_forward(self, obs):
        """Force and yaw moment (FLU) that hold the desired velocity against the drag."""
        ref = self.model
        u, v, r = self.nu_r
        current_body = obs.velocity_water - (obs.velocity_ground if obs.velocity_ground
                                             is not None else obs.velocity_water)
        # desired velocity relative to the water, FRD
        nu_rw = np.concatenate([frames.flu_to_frd(np.array([u, v, 0.0]) + current_body),
                                frames.flu_to_frd(np.array([0.0, 0.0, r]))])
        tau = -ref.hydro_force(nu_rw, np.zeros(4), 0.0, np.zeros(4))   # FRD, to hold it
        f = frames.frd_to_flu(tau[:3])
        m = frames.frd_to_flu(tau[3:])
        return np.array([f[0], f[1], m[2]])
