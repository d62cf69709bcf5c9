"""Loads the compiled hydrodynamics plugin into MuJoCo's plugin registry (once), and gives
the C warning sink compiled into the same library (warning_sink.c)."""
import ctypes
import glob
import os
from contextlib import contextmanager

import mujoco

_loaded = False
_library = None         # the library through ctypes, for the warning sink
WARNING_SINK = None     # the C function to install with mujoco.set_mju_user_warning


def library_path() -> str:
    """Path of the compiled mjauv.hydro plugin library."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    found = sorted(glob.glob(os.path.join(here, "_hydro_plugin*.so")))
    if not found:
        raise ImportError(
            "mjauv's hydrodynamics plugin is not built; run: pip install -e \".[dev]\""
        )
    return found[0]


def load() -> None:
    """Register the `mjauv.hydro` plugin with MuJoCo; later calls do nothing."""
    global _loaded
    if not _loaded:
        mujoco.mj_loadPluginLibrary(library_path())
        _loaded = True
        _load_sink()


def _load_sink() -> None:
    global _library, WARNING_SINK
    _library = ctypes.CDLL(library_path())   # the library MuJoCo loaded: the same statics
    _library.mjauv_warning.restype = ctypes.c_char_p
    _library.mjauv_warning.argtypes = [ctypes.c_int]
    WARNING_SINK = ctypes.cast(_library.mjauv_warning_sink,
                               ctypes.CFUNCTYPE(None, ctypes.c_char_p))


def warnings_pending() -> int:
    """How many MuJoCo warnings the sink holds (in this thread)."""
    return _library.mjauv_warnings_pending()


def take_warnings() -> list[str]:
    """The MuJoCo warnings the sink holds (in this thread), oldest first; empties it."""
    lib = _library
    messages = [lib.mjauv_warning(i).decode(errors="replace").strip()
                for i in range(lib.mjauv_warnings_pending())]
    lost = lib.mjauv_warnings_lost()
    if lost:
        messages.append(f"{lost} more MuJoCo warnings")
    lib.mjauv_warnings_clear()
    return messages


@contextmanager
def caught_warnings():
    """MuJoCo's warnings go to the sink inside the block (the handler before it is put
    back after); yields the list that holds them once the block is over."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(WARNING_SINK)
    taken = []
    try:
        yield taken
    finally:
        mujoco.set_mju_user_warning(previous)
        taken += take_warnings()
