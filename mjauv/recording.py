"""Rerun recordings (.rrd), written atomically: a file appears whole or not at all.

Series are buffered in numpy and sent with ``send_columns``: one call per entity, no
per-sample logging.  World frame ENU (x east, y north, z up), as in MuJoCo.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np
import pyarrow as pa
import rerun as rr

from mjauv._atomic import OutputError, atomic_path

FLUSH_TIMEOUT = 120.0    # s: the encoder's flush, bounded (rerun's own default waits forever)


@contextmanager
def recording(path: str, application_id: str = "mjauv"):
    """A RecordingStream whose data goes to ``path``; the file is moved into place when
    it is written and reads back whole (:func:`check_rrd`), else the previous file stays.

    The stream is encoded in memory (``binary_stream``) and written by Python, not by
    rerun's file sink: that sink's writer thread reports a full disk only as a log line
    (the file then lacks its footer) or dies, after which ``flush`` and ``disconnect``
    wait forever.  Here a write error is an OSError and the flush has a timeout."""
    rec = rr.RecordingStream(application_id)
    stream = rec.binary_stream()
    with atomic_path(path, suffix=".rrd", verify=check_rrd) as tmp:
        try:
            yield rec
            try:
                data = stream.read(flush=True, flush_timeout_sec=FLUSH_TIMEOUT)
            except RuntimeError as e:          # the flush timed out
                raise OutputError(f"{path}: the recording's encoder did not finish within "
                                  f"{FLUSH_TIMEOUT:g} s ({e})") from None
        finally:
            rec.disconnect()
        rest = stream.read(flush=False)
        with open(tmp, "wb") as f:
            f.write(data or b"")
            f.write(rest or b"")


def check_rrd(path: str) -> None:
    """Raise unless ``path`` is a whole .rrd: rerun's reader finds its footer (manifest)
    and one recording in it."""
    import warnings

    import rerun.chunk as rrc
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")        # "no footer" is an error here, not a warning
        reader = rrc.RrdReader(path)
        if not reader.recordings():
            raise ValueError("no recording in it")
        reader.store()                           # needs the footer: a cut file has none


def send_scalars(rec: rr.RecordingStream, entity: str, t, values) -> None:
    """A time series on the ``time`` timeline (seconds)."""
    rec.send_columns(entity, indexes=[rr.TimeColumn("time", duration=np.asarray(t, float))],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, float)))


def send_trajectory(rec: rr.RecordingStream, entity: str, t, positions_enu) -> None:
    """A moving point (one position per time) and the whole path as a static line."""
    pos = np.asarray(positions_enu, float)
    rec.send_columns(entity, indexes=[rr.TimeColumn("time", duration=np.asarray(t, float))],
                     columns=rr.Points3D.columns(positions=pos))
    rec.log(entity + "/path", rr.LineStrips3D([pos]), static=True)


def _segments(starts, ends) -> pa.Array:
    """Line segments start -> end ((N, 3) each) as rerun's LineStrip3D arrow array, built
    by numpy: rerun's own conversion of an (N, 2, 3) array loops over the strips in
    Python, which for the links of 100 hulls (400 000 segments) took longer than the run's
    whole recording otherwise."""
    from rerun.components import LineStrip3DBatch
    kind = LineStrip3DBatch._ARROW_DATATYPE          # list<fixed_size_list<float32>[3]>
    points = np.stack([starts, ends], axis=1).astype(np.float32).reshape(-1)
    values = pa.FixedSizeListArray.from_arrays(pa.array(points), type=kind.value_type)
    offsets = pa.array(np.arange(0, 2 * len(starts) + 1, 2, dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, values, type=kind)


def write_maneuver(result, path: str) -> None:
    """The trajectory and every time series of a maneuver result into ``path``."""
    s = result.series
    with recording(path, "mjauv-maneuver") as rec:
        t = s["t"]
        enu = np.column_stack([s["east"], s["north"], -s["depth"]])
        send_trajectory(rec, "world/vehicle", t, enu)
        for key in s:
            if key != "t":
                send_scalars(rec, f"series/{key}", t, s[key])
        text = "\n".join(f"{k}: {v}" for k, v in result.metrics.items())
        rec.log("metrics", rr.TextDocument(text), static=True)


def write_run(result, scenario, path: str) -> None:
    """A scenario run: hull meshes with poses and trails, the leader reference, acoustic
    links over time, current arrows (at each hull every period, and the field around the
    fleet every 10 s, drawn 10x: 0.1 m/s is a 1 m arrow), every error and actuator as a
    time series, events as a text log, and a blueprint (3D view beside error and actuator
    plots)."""
    import rerun.blueprint as rrb

    from mjauv import vehicles
    from mjauv.simulation import COMMANDS

    s = result.series
    t = s["t"]
    times = [rr.TimeColumn("time", duration=t)]
    names = [v.name for v in scenario.vehicles]
    hull_mesh = str(vehicles.vehicle_dir() / "meshes" / "hull_low.stl")  # 900 triangles
    with recording(path, "mjauv") as rec:
        rec.send_blueprint(rrb.Blueprint(rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="fleet"),
            rrb.Vertical(rrb.TimeSeriesView(origin="/errors", name="errors"),
                         rrb.TimeSeriesView(origin="/actuators", name="actuators")),
            column_shares=[3, 2])))
        if scenario.environment.seabed_depth is not None:
            z = -scenario.environment.seabed_depth
            lo, hi = s["position"][..., :2].min(axis=(0, 1)) - 20, s["position"][..., :2].max(
                axis=(0, 1)) + 20
            rec.log("world/seabed", rr.Boxes3D(centers=[[(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2,
                                                         z - 0.05]],
                                               sizes=[[hi[0] - lo[0], hi[1] - lo[1], 0.1]],
                                               colors=[[120, 110, 90, 80]]), static=True)
        for i, name in enumerate(names):
            base = f"world/{name}"
            rec.log(f"{base}/hull", rr.Asset3D(path=hull_mesh), static=True)
            q = s["quaternion"][:, i]                    # w x y z -> x y z w
            rec.send_columns(base, indexes=times, columns=rr.Transform3D.columns(
                translation=s["position"][:, i], quaternion=q[:, [1, 2, 3, 0]]))
            rec.log(f"world/trails/{name}", rr.LineStrips3D([s["position"][:, i]]), static=True)
            for j, a in enumerate(COMMANDS):
                if np.any(s["commands"][:, i, j]) or np.any(s["actual"][:, i, j]):
                    send_scalars(rec, f"actuators/{name}/{a}/command", t, s["commands"][:, i, j])
                    send_scalars(rec, f"actuators/{name}/{a}/actual", t, s["actual"][:, i, j])
        if np.all(np.isfinite(s["reference"])):
            rec.log("world/reference/path", rr.LineStrips3D([s["reference"]],
                                                            colors=[[60, 200, 60]]), static=True)
            rec.send_columns("world/reference/point", indexes=times,
                             columns=rr.Points3D.columns(positions=s["reference"]))
        # acoustic links: the pairs that delivered in each control period (vehicle to vehicle)
        pos = s["position"]
        n = len(names)
        k, a, b = np.nonzero(s["links"][:, :n, :n])
        if len(k):
            lengths = np.bincount(k, minlength=len(t)).tolist()
            rec.send_columns("world/links", indexes=times, columns=rr.LineStrips3D.columns(
                strips=_segments(pos[k, a], pos[k, b])).partition(lengths))
        rec.send_columns("world/current", indexes=times, columns=rr.Arrows3D.columns(
            origins=pos.reshape(-1, 3), vectors=(s["current"] * 10.0).reshape(-1, 3)
        ).partition([len(names)] * len(t)))
        field = result.current_field
        if field:
            ft = np.array([f[0] for f in field])
            pts = np.concatenate([f[1] for f in field])
            vecs = np.concatenate([f[2] for f in field])
            if np.any(vecs):
                rec.send_columns("world/current_field",
                                 indexes=[rr.TimeColumn("time", duration=ft)],
                                 columns=rr.Arrows3D.columns(
                                     origins=pts, vectors=vecs * 10.0,
                                     colors=np.tile([[80, 160, 255, 255]], (len(pts), 1))
                                 ).partition([len(f[1]) for f in field]))
        for key in ("formation_error", "tracking_error", "edge_error"):
            if key in s:
                send_scalars(rec, f"errors/{key}", t, s[key])
        if "connected" in s:            # 1 while the in-range graph is one component
            send_scalars(rec, "graph/connected", t, s["connected"].astype(float))
        if "follower_errors" in s:
            followers = [v.name for v in scenario.vehicles if v.role == "follower"]
            for j, name in enumerate(followers):
                send_scalars(rec, f"errors/followers/{name}", t, s["follower_errors"][:, j])
        if "observer_error" in s:
            for i, name in enumerate(names):
                if np.any(np.isfinite(s["observer_error"][:, i])):
                    send_scalars(rec, f"errors/observer/{name}", t, s["observer_error"][:, i])
        for key in s:
            if key.startswith("controller/"):
                for i, name in enumerate(names):
                    if np.any(np.isfinite(s[key][:, i])):
                        send_scalars(rec, f"controller/{name}/{key.split('/', 1)[1]}", t,
                                     s[key][:, i])
        if result.coverage_grid is not None:
            # the searched region as a picture: covered cells light, gaps dark; row 0 is
            # the region's near edge (across = 0), so flip for an image's top-down rows
            grid = np.flipud(np.asarray(result.coverage_grid, bool))
            rec.log("coverage/grid", rr.Image(np.where(grid, 230, 40).astype(np.uint8)),
                    static=True)
        if result.events:
            et = np.array([e[0] for e in result.events])
            rec.send_columns("events", indexes=[rr.TimeColumn("time", duration=et)],
                             columns=rr.TextLog.columns(text=[e[1] for e in result.events]))
