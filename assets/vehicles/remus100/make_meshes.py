"""Generate visual meshes (binary STL) of the REMUS 100 AUV.

Hull: Myring (1976) body of revolution with the REMUS 100 parameters of
Prestero (2001), "Verification of a six-degree of freedom simulation model for
the REMUS autonomous underwater vehicle", MIT/WHOI, Table 2.1.

Frame (MuJoCo body frame): x forward, y port, z up, metres, origin at the
centre of buoyancy, 0.611 m aft of the nose tip on the centreline.
Usage: python make_meshes.py   (numpy only; writes into ./meshes next to this file)
"""
import os

import numpy as np

# Prestero (2001) Table 2.1 [m, rad]
A, A_OFF, B, C, C_OFF = 0.191, 0.0165, 0.654, 0.541, 0.0368
N_EXP, THETA, D = 2.0, 0.436 / 2, 0.191
L = A + B + C - A_OFF - C_OFF    # total length, 1.3327
L_F = A + B - A_OFF              # start of tail section, 0.8285
X_NOSE = 0.611                   # nose tip x in the CB frame


def myring_radius(s):
    """Hull radius r(s) [m] at distance s aft of the nose tip (Prestero Table 2.1)."""
    s = np.asarray(s, dtype=float)
    nose = 0.5 * D * np.clip(1 - ((s + A_OFF - A) / A) ** 2, 0, None) ** (1 / N_EXP)
    t = s - L_F
    tail = (0.5 * D - (1.5 * D / C**2 - np.tan(THETA) / C) * t**2
            + (D / C**3 - np.tan(THETA) / C**2) * t**3)
    return np.where(s < A - A_OFF, nose, np.where(s <= L_F, 0.5 * D, tail))


def revolve(x, r, n=48):
    """Closed mesh of revolution about the x axis; x increasing.

    Each end is closed by a fan around an axial vertex (a flat disc cap if the
    end radius is > 0, or an apex if it is 0). Returns (vertices, faces)."""
    x, r = np.asarray(x, float), np.asarray(r, float)
    keep = np.ones(len(x), bool)
    keep[[0, -1]] = r[[0, -1]] > 0           # zero-radius ends become apexes
    xs, rs = x[keep], r[keep]
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack(np.broadcast_arrays(xs[:, None], rs[:, None] * np.cos(phi),
                                        rs[:, None] * np.sin(phi)), -1).reshape(-1, 3)
    verts = np.vstack([ring, [[x[0], 0, 0], [x[-1], 0, 0]]])
    m, k = len(xs), np.arange(n)
    k1 = (k + 1) % n
    faces = []
    for j in range(m - 1):                   # lateral quads -> two triangles
        a, b = j * n + k, j * n + k1
        c, d = a + n, b + n
        faces += [np.stack([a, b, d], 1), np.stack([a, d, c], 1)]
    lo, hi = len(ring), len(ring) + 1
    faces.append(np.stack([np.full(n, lo), k1, k], 1))                  # -x cap
    faces.append(np.stack([np.full(n, hi), (m - 1) * n + k, (m - 1) * n + k1], 1))
    return verts, np.vstack(faces)


def hull(n_nose=45, n_mid=8, n_tail=67, n_around=48):
    """Myring hull, 120 axial stations clustered towards the blunt nose."""
    s_nose = (A - A_OFF) * (1 - np.cos(0.5 * np.pi * np.linspace(0, 1, n_nose + 1)))
    s_mid = np.linspace(A - A_OFF, L_F, n_mid + 1)
    s_tail = np.linspace(L_F, L, n_tail)
    s = np.concatenate([s_nose[:-1], s_mid[:-1], s_tail])
    s = s[::-1]                              # x = X_NOSE - s must increase
    return revolve(X_NOSE - s, myring_radius(s), n_around)


def naca00xx(n=25, t=0.12):
    """NACA 4-digit symmetric section (closed trailing edge) as a closed loop
    of (x/c, y/c) points, leading edge first, going over the +y side."""
    xc = 0.5 * (1 - np.cos(np.pi * np.linspace(0, 1, n)))
    yt = 5 * t * (0.2969 * np.sqrt(xc) - 0.1260 * xc - 0.3516 * xc**2
                  + 0.2843 * xc**3 - 0.1036 * xc**4)
    return np.vstack([np.c_[xc, yt], np.c_[xc[-2:0:-1], -yt[-2:0:-1]]])


def loft(sections):
    """Closed mesh through a list of (m, 3) point loops, with fan caps at
    both ends around the loop centroids. Loops must wind consistently."""
    m = len(sections[0])
    verts = np.vstack(list(sections) + [sections[0].mean(0), sections[-1].mean(0)])
    k = np.arange(m)
    k1 = (k + 1) % m
    faces = []
    for j in range(len(sections) - 1):
        a, b = j * m + k, j * m + k1
        faces += [np.stack([a, b, b + m], 1), np.stack([a, b + m, a + m], 1)]
    lo, hi = len(verts) - 2, len(verts) - 1
    last = (len(sections) - 1) * m
    faces += [np.stack([np.full(m, lo), k1, k], 1),
              np.stack([np.full(m, hi), last + k, last + k1], 1)]
    return verts, np.vstack(faces)


def fin(c_root=0.0905, c_tip=0.059, span=0.0857, root_ext=0.0):
    """Control fin: NACA 0012, trapezoidal, unswept quarter-chord line.
    Origin on the fin post at the root; span +z, leading edge towards +x.
    root_ext > 0 extends the root section inboard (z < 0) to bury it in the hull."""
    sec = naca00xx()
    stations = [(c_root, -root_ext)] * (root_ext > 0) + [(c_root, 0.0), (c_tip, span)]
    loops = [np.c_[c * (0.25 - sec[:, 0]), c * sec[:, 1], np.full(len(sec), z)]
             for c, z in stations]
    return loft(loops)


def propeller(diameter=0.14, hub_r=0.012, hub_len=0.036, pitch=0.12, n_blades=3):
    """Three-bladed visual propeller: hub along x, twisted elliptic-section
    blades in the y-z plane with pitch angle atan(pitch / (2 pi r))."""
    xh = np.linspace(-hub_len / 2, hub_len / 2, 9)
    u = np.clip((-hub_len / 4 - xh) / (hub_len / 4), 0, 1)
    parts = [revolve(xh, hub_r * np.sqrt(1 - u**2), 24)]  # cylinder, rounded aft end
    psi = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    rad = np.linspace(0.7 * hub_r, diameter / 2, 12)
    frac = (rad - rad[0]) / (rad[-1] - rad[0])
    chord = 0.030 * np.sqrt(1 - 0.75 * frac**2)      # rounded-ish taper to the tip
    thick = 0.004 * (1 - 0.6 * frac)
    loops = []
    for r, c, t in zip(rad, chord, thick, strict=True):
        p = np.arctan2(pitch, 2 * np.pi * r)
        ec, et = np.array([np.sin(p), np.cos(p), 0]), np.array([np.cos(p), -np.sin(p), 0])
        u, v = 0.5 * c * np.cos(psi), 0.5 * t * np.sin(-psi)
        loops.append(np.array([0, 0, r]) + u[:, None] * ec + v[:, None] * et)
    blade = loft(loops)
    for i in range(n_blades):
        a = 2 * np.pi * i / n_blades
        rot = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        parts.append((blade[0] @ rot.T, blade[1]))
    verts, faces, off = [], [], 0
    for v, f in parts:
        verts.append(v)
        faces.append(f + off)
        off += len(v)
    return np.vstack(verts), np.vstack(faces)


def check_closed(faces):
    """Assert every edge is used exactly twice, once in each direction."""
    e = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    fwd = {tuple(x) for x in e}
    assert len(fwd) == len(e), "edge used twice in the same direction"
    assert all((b, a) in fwd for a, b in fwd), "open (boundary) edge"


def mass_props(verts, faces):
    """Enclosed volume and volume centroid (divergence theorem) and area."""
    p0, p1, p2 = (verts[faces[:, i]] for i in range(3))
    dv = np.einsum("ij,ij->i", p0, np.cross(p1, p2)) / 6
    vol = dv.sum()
    centroid = (dv[:, None] * (p0 + p1 + p2) / 4).sum(0) / vol
    area = 0.5 * np.linalg.norm(np.cross(p1 - p0, p2 - p0), axis=1)
    return vol, centroid, area


def write_stl(path, verts, faces):
    """Write a binary STL file."""
    tri = verts[faces].astype(np.float32)
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
    rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"], rec["v"] = nrm, tri
    with open(path, "wb") as f:
        f.write(b"mjauv REMUS 100 mesh, metres, CB frame".ljust(80, b" "))
        f.write(np.uint32(len(tri)).tobytes())
        f.write(rec.tobytes())


def main():
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "meshes")
    os.makedirs(out, exist_ok=True)
    def hull_low():
        """A coarse hull (about 900 triangles) for recordings of large fleets."""
        return hull(n_nose=10, n_mid=2, n_tail=16, n_around=16)

    for name, make in (("hull", hull), ("hull_low", hull_low), ("fin", fin),
                       ("propeller", propeller)):
        verts, faces = make()
        check_closed(faces)
        vol, cen, area = mass_props(verts, faces)
        assert vol > 0, f"{name}: inward-facing normals"
        write_stl(os.path.join(out, name + ".stl"), verts, faces)
        print(f"{name}.stl: {len(faces)} triangles, volume {vol:.6g} m^3")
        if name == "hull":
            cap = np.ptp(verts[faces][:, :, 0], axis=1) < 1e-12   # flat end discs
            r_max = np.abs(verts[:, 1:]).max()
            print(f"  centroid x (CB)    {cen[0]:+.5f} m")
            print(f"  wetted (lateral)   {area[~cap].sum():.4f} m^2"
                  f"  (+ end caps {area[cap].sum():.4f} m^2)")
            print(f"  frontal area       {np.pi * r_max**2:.5f} m^2"
                  f"  (48-gon {24 * r_max**2 * np.sin(2 * np.pi / 48):.5f} m^2)")
            print(f"  x range            [{verts[:, 0].min():+.4f}, {verts[:, 0].max():+.4f}] m")


if __name__ == "__main__":
    main()
