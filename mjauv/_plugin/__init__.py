"""Loads the compiled hydrodynamics plugin into MuJoCo's plugin registry (once)."""
import glob
import os

import mujoco

_loaded = False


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
