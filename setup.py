"""Builds the hydrodynamics engine plugin (mjauv/_plugin/hydro.c, with the warning sink of
warning_sink.c) against the mujoco wheel.

The plugin is a C shared library that MuJoCo loads with mj_loadPluginLibrary; it is built
as a setuptools extension only to reuse the compiler set-up.  It links to the libmujoco
shipped inside the mujoco wheel; at run time mjauv imports mujoco first, so the already
loaded libmujoco (same soname) satisfies the link.
"""
import os

import mujoco
from setuptools import Extension, setup

_MUJOCO_DIR = os.path.dirname(mujoco.__file__)

setup(
    ext_modules=[
        Extension(
            "mjauv._hydro_plugin",
            sources=["mjauv/_plugin/hydro.c", "mjauv/_plugin/warning_sink.c"],
            include_dirs=[os.path.join(_MUJOCO_DIR, "include")],
            library_dirs=[_MUJOCO_DIR],
            libraries=[f":libmujoco.so.{mujoco.__version__}"],
            extra_compile_args=["-O2", "-std=c11", "-Wall", "-Wno-unused-function"],
        )
    ]
)
