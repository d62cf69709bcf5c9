"""Rerun recordings (.rrd), written atomically: a file appears whole or not at all.

Series are buffered in numpy and sent with ``send_columns``: one call per entity, no
per-sample logging.  World frame ENU (x east, y north, z up), as in MuJoCo.
"""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager

import numpy as np
import rerun as rr


@contextmanager
def recording(path: str, application_id: str = "mjauv"):
    """A RecordingStream saving to ``path``; the file is moved into place on success."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(suffix=".rrd", dir=folder)
    os.close(fd)
    rec = rr.RecordingStream(application_id)
    try:
        rec.save(tmp)
        yield rec
        rec.flush()
        rec.disconnect()
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        rec.disconnect()
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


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
