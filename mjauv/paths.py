"""Leader reference paths: position, velocity, acceleration and path yaw as functions of time.

World ENU (m, m/s, m/s^2); yaw counter-clockwise from east (rad), the direction of travel.
Every path is evaluated on a scalar t or an array of times (vectorised), so the
simulation can draw the whole reference and metrics can compare against it.
Parameters as validated by mjauv.scenario (LeaderConfig.params).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from mjauv.errors import MjauvError


class Path:
    """r(t): ``sample(t) -> (position (..., 3), velocity (..., 3))``, and r''(t):
    ``acceleration(t)`` (exact where the path has a closed form, else a central difference
    of the velocity)."""

    def sample(self, t):
        raise NotImplementedError

    def acceleration(self, t, h=1e-3):
        t = np.asarray(t, float)
        return (self.sample(t + h)[1] - self.sample(t - h)[1]) / (2 * h)

    def __call__(self, t: float) -> dict:
        p, v = self.sample(np.asarray(t, float))
        return {"position": p, "velocity": v, "acceleration": self.acceleration(t),
                "yaw": math.atan2(v[1], v[0])}


class Circle(Path):
    def __init__(self, center, radius, speed, direction="ccw", phase=0.0, climb_rate=0.0):
        self.c, self.R, self.U = np.asarray(center, float), float(radius), float(speed)
        self.sign = 1.0 if direction == "ccw" else -1.0
        self.phase, self.climb = float(phase), float(climb_rate)

    def sample(self, t):
        t = np.asarray(t, float)
        a = self.phase + self.sign * self.U / self.R * t
        p = np.stack([self.c[0] + self.R * np.cos(a), self.c[1] + self.R * np.sin(a),
                      self.c[2] + self.climb * t], axis=-1)
        w = self.sign * self.U / self.R
        v = np.stack([-self.R * w * np.sin(a), self.R * w * np.cos(a),
                      np.full_like(a, self.climb)], axis=-1)
        return p, v

    def acceleration(self, t, h=None):
        a = self.phase + self.sign * self.U / self.R * np.asarray(t, float)
        w2 = (self.U / self.R) ** 2                      # centripetal U^2 / R, inwards
        return np.stack([-self.R * w2 * np.cos(a), -self.R * w2 * np.sin(a),
                         np.zeros_like(a)], axis=-1)


class Line(Path):
    def __init__(self, start, yaw, speed):
        self.p0 = np.asarray(start, float)
        self.v = float(speed) * np.array([np.cos(yaw), np.sin(yaw), 0.0])

    def sample(self, t):
        t = np.asarray(t, float)
        if t.ndim == 0:                      # one time: the simulation's every period
            return self.p0 + self.v * float(t), self.v.copy()
        t = t[..., None]
        return self.p0 + self.v * t, np.broadcast_to(self.v, t.shape[:-1] + (3,)).copy()

    def acceleration(self, t, h=None):
        return np.zeros(np.shape(t) + (3,))


class Polyline(Path):
    """Constant speed along straight legs through ``points`` (optionally looping)."""

    def __init__(self, points, speed, loop=False):
        pts = np.asarray(points, float)
        if loop:
            pts = np.vstack([pts, pts[:1]])
        self.pts, self.U, self.loop = pts, float(speed), loop
        legs = np.diff(pts, axis=0)
        self.length = np.linalg.norm(legs, axis=1)
        if np.any(self.length <= 0):
            raise MjauvError("leader.points: consecutive points must differ")
        self.s = np.concatenate([[0.0], np.cumsum(self.length)])
        self.dirs = legs / self.length[:, None]

    def sample(self, t):
        t = np.asarray(t, float)
        s = self.U * t
        total = self.s[-1]
        s = np.mod(s, total) if self.loop else np.clip(s, 0.0, total)
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.length) - 1)
        p = self.pts[k] + self.dirs[k] * (s - self.s[k])[..., None]
        v = self.dirs[k] * self.U
        if not self.loop:
            v = np.where((self.U * t >= total)[..., None], 0.0, v)
        return p, v

    def acceleration(self, t, h=None):
        return np.zeros(np.shape(t) + (3,))       # straight legs; the corners turn at once


def lawnmower(origin, length, width, spacing, speed, yaw):
    """Back-and-forth lanes ``length`` long, ``spacing`` apart, covering ``width``."""
    n = int(np.floor(width / spacing)) + 1
    c, s = np.cos(yaw), np.sin(yaw)
    along, across = np.array([c, s, 0.0]), np.array([-s, c, 0.0])
    o = np.asarray(origin, float)
    pts = []
    for i in range(n):
        a, b = (0.0, length) if i % 2 == 0 else (length, 0.0)
        pts += [o + across * i * spacing + along * a, o + across * i * spacing + along * b]
    return Polyline(pts, speed)


class Exosystem(Path):
    """Linear exosystem x' = A x, position = C x (exact matrix exponential)."""

    def __init__(self, A, x0, C):
        self.A, self.x0, self.C = np.asarray(A, float), np.asarray(x0, float), np.asarray(C, float)

    def sample(self, t):
        t = np.asarray(t, float)
        ts = np.atleast_1d(t)
        X = np.array([expm(self.A * ti) @ self.x0 for ti in ts])
        p, v = X @ self.C.T, (X @ self.A.T) @ self.C.T
        if t.ndim == 0:
            return p[0], v[0]
        return p, v

    def acceleration(self, t, h=None):
        t = np.asarray(t, float)
        A2 = self.A @ self.A
        a = np.array([self.C @ A2 @ expm(self.A * ti) @ self.x0 for ti in np.atleast_1d(t)])
        return a[0] if t.ndim == 0 else a


def make_path(leader) -> Path:
    """The path of a scenario's LeaderConfig."""
    p, kind = dict(leader.params), leader.type
    if kind == "circle":
        return Circle(p["center"], p["radius"], p["speed"], p.get("direction", "ccw"),
                      p.get("phase", 0.0))
    if kind == "helix":
        return Circle(p["center"], p["radius"], p["speed"], p.get("direction", "ccw"),
                      p.get("phase", 0.0), p.get("climb_rate", 0.0))
    if kind == "line":
        return Line(p["start"], p.get("yaw", 0.0), p["speed"])
    if kind == "waypoints":
        return Polyline(p["points"], p["speed"], p.get("loop", False))
    if kind == "lawnmower":
        return lawnmower(p["origin"], p["length"], p["width"], p["spacing"], p["speed"],
                         p.get("yaw", 0.0))
    if kind == "exosystem":
        return Exosystem(p["A"], p["x0"], p["C"])
    raise MjauvError(f"leader.type: unknown path type {kind!r}")
