"""Independent reference model: Prestero/Fossen 6-DOF equations, numpy + scipy only.

The test oracle for the MuJoCo plugin.  Same coefficient source (coefficients.toml, via
mjauv.vehicles, which does not need MuJoCo for this), but nothing else shared: Fossen's
matrix form in NED/FRD with a quaternion attitude, the added mass on the left-hand side

    (M_RB + M_A) nu_dot = tau_h(nu_r, actuators) + g(eta) - C_RB(nu) nu - M_A a_c

integrated with scipy's solve_ivp, actuator servos and motors as ODE states.
nu_r = nu - nu_c is the velocity relative to a constant current; a_c = w x v_c (the
current seen turning in the body frame).  (The plugin also takes time-varying and spatial
currents, with the Froude-Krylov force rho V Dv_c/Dt; the reference model is for constant
currents, where that force vanishes.)

State vector x: p_ned(3), q_ned_frd(4: w x y z), nu(6: u v w p q r, FRD), fin angles(4),
propeller rpm(1), tunnel thrusts(4).  Commands: fin angles (rad, fin order
mjauv.vehicles.FINS), rpm, tunnel thrusts (N, order mjauv.vehicles.TUNNELS).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from mjauv import frames, vehicles

N_FIN, N_TUNNEL = 4, 4
I_POS, I_QUAT, I_NU, I_FIN, I_RPM, I_TUN = 0, 3, 7, 13, 17, 18
N_STATE = 22


def _cross(a, b):
    """Cross product of two 3-vectors (np.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


@dataclass
class Commands:
    """Actuator commands held constant (or set per control period by a controller)."""
    fins: np.ndarray = field(default_factory=lambda: np.zeros(N_FIN))
    rpm: float = 0.0
    tunnels: np.ndarray = field(default_factory=lambda: np.zeros(N_TUNNEL))

    @classmethod
    def rudder_stern(cls, rudder=0.0, stern_plane=0.0, rpm=0.0, tunnels=None):
        """Prestero's rudder and stern-plane angles (rad) on the four fins."""
        return cls(np.array([rudder, rudder, stern_plane, stern_plane]), rpm,
                   np.zeros(N_TUNNEL) if tunnels is None else np.asarray(tunnels, float))


class ReferenceModel:
    """The REMUS 100 (or its hover variant) as a plain ODE."""

    def __init__(self, variant="remus100", coefficient_set="adjusted", fin_model="surfaces",
                 current_ned=(0.0, 0.0, 0.0), overrides=None):
        if variant not in vehicles.VARIANTS:
            raise ValueError(f"unknown vehicle {variant!r}")
        self.variant = variant
        self.lumped = fin_model == "lumped"
        data = vehicles.vehicle_data()
        cfg = {k: float(v) for k, v in vehicles.plugin_config(
            coefficient_set, fin_model, overrides=overrides).items()
            if k not in ("fin_model", "current")}
        self.c = cfg
        mp = vehicles.mass_properties()
        self.m = mp["mass"]
        self.W, self.B = mp["weight"], cfg["buoyancy"]
        self.rg = np.array(mp["cg"])
        self.I = np.diag(mp["inertia_cb"])
        self.current = np.asarray(current_ned, float)
        c = cfg
        MA = np.zeros((6, 6))
        MA[0, 0] = -c["Xudot"]
        MA[1, 1], MA[1, 5] = -c["Yvdot"], -c["Yrdot"]
        MA[2, 2], MA[2, 4] = -c["Zwdot"], -c["Zqdot"]
        MA[3, 3] = -c["Kpdot"]
        MA[4, 2], MA[4, 4] = -c["Mwdot"], -c["Mqdot"]
        MA[5, 1], MA[5, 5] = -c["Nvdot"], -c["Nrdot"]
        S = _skew(self.rg)
        MRB = np.block([[self.m * np.eye(3), -self.m * S], [self.m * S, self.I]])
        self.MA, self.MRB = MA, MRB
        self.M_inv = np.linalg.inv(MRB + MA)
        # fins and thrusters in FRD
        self.fin_r = np.array([frames.flu_to_frd(f["cp"]) for f in vehicles.fin_layout().values()])
        self.fin_n = np.array([frames.flu_to_frd(f["force"])
                               for f in vehicles.fin_layout().values()])
        self.fin_rudder = np.abs(self.fin_n[:, 1]) > np.abs(self.fin_n[:, 2])
        pr = data["propeller"]
        self.prop_r = np.array([pr["x"], 0.0, 0.0])
        self.has_tunnels = variant == "remus100_hover"
        tl = vehicles.tunnel_layout()
        self.tun_r = np.array([frames.flu_to_frd(t["pos"]) for t in tl.values()])
        self.tun_n = np.array([frames.flu_to_frd(t["axis"]) for t in tl.values()])
        fins = data["fins"]
        self.fin_max = math.radians(fins["max_deg"])
        self.rpm_max = pr["rpm_max"]
        self.tunnel_max = data["tunnel"]["max_thrust"]

    # ------------------------------------------------------------------ forces
    def lift_coefficient(self, alpha):
        """Fin lift coefficient: linear to the stall angle, then blended into flat plate."""
        c = self.c
        linear = c["fin_lift_slope"] * alpha
        excess = abs(alpha) - c["fin_stall"]
        if excess <= 0:
            return linear
        sigma = 1 - math.exp(-(excess / c["fin_stall_width"]) ** 2)
        flat = 2 * math.copysign(math.sin(alpha) ** 2 * math.cos(alpha), alpha)
        return (1 - sigma) * linear + sigma * flat

    def hydro_force(self, nu_r, fins, rpm, tunnels):
        """Hydrodynamic force/moment (FRD, about CB) excluding -M_A nu_r_dot (eq. 4.49)."""
        c = self.c
        u, v, w, p, q, r = nu_r
        hull = 0.0 if self.lumped else 1.0
        Yuv = c["Yuv"] - hull * c["Yuvf"]
        Yur = c["Yur"] - hull * c["Yurf"]
        Zuw = c["Zuw"] - hull * c["Zuwf"]
        Zuq = c["Zuq"] - hull * c["Zuqf"]
        Muw = c["Muw"] - hull * c["Muwf"]
        Muq = c["Muq"] - hull * c["Muqf"]
        Nuv = c["Nuv"] - hull * c["Nuvf"]
        Nur = c["Nur"] - hull * c["Nurf"]
        tau = np.array([
            c["Xuu"] * u * abs(u) + c["Xwq"] * w * q + c["Xqq"] * q * q + c["Xvr"] * v * r
            + c["Xrr"] * r * r,
            c["Yvv"] * v * abs(v) + c["Yrr"] * r * abs(r) + Yur * u * r + c["Ywp"] * w * p
            + c["Ypq"] * p * q + Yuv * u * v,
            c["Zww"] * w * abs(w) + c["Zqq"] * q * abs(q) + Zuq * u * q + c["Zvp"] * v * p
            + c["Zrp"] * r * p + Zuw * u * w,
            c["Kpp"] * p * abs(p),
            c["Mww"] * w * abs(w) + c["Mqq"] * q * abs(q) + Muq * u * q + c["Mvp"] * v * p
            + c["Mrp"] * r * p + Muw * u * w,
            c["Nvv"] * v * abs(v) + c["Nrr"] * r * abs(r) + Nur * u * r + c["Nwp"] * w * p
            + c["Npq"] * p * q + Nuv * u * v,
        ])
        if self.lumped:
            dr = np.mean(fins[self.fin_rudder] * self.fin_n[self.fin_rudder, 1])
            ds = np.mean(-fins[~self.fin_rudder] * self.fin_n[~self.fin_rudder, 2])
            tau[1] += c["Yuudr"] * u * u * dr
            tau[2] += c["Zuuds"] * u * u * ds
            tau[4] += c["Muuds"] * u * u * ds
            tau[5] += c["Nuudr"] * u * u * dr
        else:
            omega = nu_r[3:]
            half_rho_S = 0.5 * c["rho"] * c["fin_area"]
            for i in range(N_FIN):
                vf = nu_r[:3] + _cross(omega, self.fin_r[i])
                un, vn = vf[0], vf @ self.fin_n[i]
                U2 = un * un + vn * vn
                if U2 < 1e-12:
                    continue
                alpha = fins[i] - math.atan2(vn, un)
                alpha = math.atan2(math.sin(alpha), math.cos(alpha))
                F = half_rho_S * self.lift_coefficient(alpha) * U2 * self.fin_n[i]
                tau[:3] += F
                tau[3:] += _cross(self.fin_r[i], F)
        # propeller (thrust along +x on the axis, torque about -x for forward thrust)
        n = rpm / 60.0
        D = c["prop_diameter"]
        Va = (1 - c["prop_wake"]) * u
        T = (1 - c["prop_thrust_deduction"]) * c["rho"] * D**4 * (
            c["KT0"] * n * abs(n) + c["KTJ"] * (Va / D) * abs(n))
        Q = c["rho"] * D**5 * (c["KQ0"] * n * abs(n) + c["KQJ"] * (Va / D) * abs(n))
        tau[0] += T
        tau[3] -= Q
        if self.has_tunnels:
            for i in range(N_TUNNEL):
                F = tunnels[i] * self.tun_n[i]
                tau[:3] += F
                tau[3:] += _cross(self.tun_r[i], F)
        return tau

    def restoring(self, R):
        """Weight at CG and buoyancy at CB as body force/moment (FRD), NED z down."""
        down = R.T @ np.array([0.0, 0.0, 1.0])
        f = (self.W - self.B) * down
        return np.concatenate([f, _cross(self.rg, self.W * down)])

    def coriolis_rb(self, nu):
        """C_RB(nu) nu of the rigid body about CB (Fossen 2011, eq. 3.60 form)."""
        v, w = nu[:3], nu[3:]
        m, rg = self.m, self.rg
        f = m * (_cross(w, v) + _cross(w, _cross(w, rg)))
        t = _cross(w, self.I @ w) + m * _cross(rg, _cross(w, v))
        return np.concatenate([f, t])

    def accelerations(self, x, cmd: Commands, extra_tau=None):
        """nu_dot (FRD) at state x; ``extra_tau``: an applied body wrench (FRD, about CB)."""
        q = x[I_QUAT:I_QUAT + 4]
        R = frames.quat_to_mat(q)
        nu = x[I_NU:I_NU + 6]
        vc = R.T @ self.current
        nu_r = nu.copy()
        nu_r[:3] -= vc
        tau = self.hydro_force(nu_r, x[I_FIN:I_FIN + 4], x[I_RPM], x[I_TUN:I_TUN + 4])
        tau += self.restoring(R) - self.coriolis_rb(nu)
        if extra_tau is not None:
            tau = tau + extra_tau
        a_c = np.concatenate([_cross(nu[3:], vc), np.zeros(3)])
        return self.M_inv @ (tau - self.MA @ a_c)

    def derivative(self, t, x, cmd: Commands):
        """dx/dt of the full state."""
        c = self.c
        q = x[I_QUAT:I_QUAT + 4]
        R = frames.quat_to_mat(q)
        nu = x[I_NU:I_NU + 6]
        dx = np.zeros(N_STATE)
        dx[I_POS:I_POS + 3] = R @ nu[:3]
        w, (qw, qx, qy, qz) = nu[3:], q
        dx[I_QUAT:I_QUAT + 4] = 0.5 * np.array([
            -qx * w[0] - qy * w[1] - qz * w[2],
            qw * w[0] + qy * w[2] - qz * w[1],
            qw * w[1] - qx * w[2] + qz * w[0],
            qw * w[2] + qx * w[1] - qy * w[0],
        ]) + (1.0 - q @ q) * q  # keeps |q| = 1 against drift
        dx[I_NU:I_NU + 6] = self.accelerations(x, cmd)
        fin_cmd = np.clip(cmd.fins, -self.fin_max, self.fin_max)
        rate = c["fin_rate"]
        dx[I_FIN:I_FIN + 4] = np.clip((fin_cmd - x[I_FIN:I_FIN + 4]) / c["fin_tau"], -rate, rate)
        rpm_cmd = float(np.clip(cmd.rpm, -self.rpm_max, self.rpm_max))
        dx[I_RPM] = (rpm_cmd - x[I_RPM]) / c["prop_tau"]
        if self.has_tunnels:
            tun_cmd = np.clip(cmd.tunnels, -self.tunnel_max, self.tunnel_max)
            dx[I_TUN:I_TUN + 4] = (tun_cmd - x[I_TUN:I_TUN + 4]) / c["tunnel_tau"]
        return dx

    # ------------------------------------------------------------------ running
    @staticmethod
    def initial_state(p_ned=(0, 0, 0), rpy=(0, 0, 0), nu=(0, 0, 0, 0, 0, 0), fins=None,
                      rpm=0.0, tunnels=None):
        """State vector from position (NED), Euler angles (rad), nu (FRD) and actuators."""
        x = np.zeros(N_STATE)
        x[I_POS:I_POS + 3] = p_ned
        x[I_QUAT:I_QUAT + 4] = frames.mat_to_quat(frames.rot_zyx(*rpy))
        x[I_NU:I_NU + 6] = nu
        if fins is not None:
            x[I_FIN:I_FIN + 4] = fins
        x[I_RPM] = rpm
        if tunnels is not None:
            x[I_TUN:I_TUN + 4] = tunnels
        return x

    def simulate(self, x0, duration, commands: Commands | None = None, controller=None,
                 control_period=0.1, sample_period=0.05, rtol=1e-9, atol=1e-10):
        """Integrate for ``duration`` s.

        Either fixed ``commands``, or ``controller(t, x) -> Commands`` called every
        ``control_period`` s (commands held in between, like the MuJoCo runner).
        Returns (t, X): sample times and states, X of shape (len(t), N_STATE).
        """
        x = np.asarray(x0, float).copy()
        n_seg = 1 if controller is None else int(round(duration / control_period))
        seg = duration / n_seg
        ts, xs = [0.0], [x.copy()]
        for k in range(n_seg):
            t0 = k * seg
            cmd = commands if controller is None else controller(t0, x)
            cmd = cmd if cmd is not None else Commands()
            t_eval = np.arange(t0 + sample_period, t0 + seg + 1e-9, sample_period)
            sol = solve_ivp(self.derivative, (t0, t0 + seg), x, args=(cmd,), method="DOP853",
                            rtol=rtol, atol=atol, t_eval=t_eval if len(t_eval) else None)
            if not sol.success:
                raise RuntimeError(sol.message)
            x = sol.y[:, -1].copy()
            if len(t_eval):
                ts.extend(sol.t)
                xs.extend(sol.y.T)
        return np.array(ts), np.array(xs)
