"""mjauv: a MuJoCo testbed for multi-AUV formation control on real torpedo hulls."""
from mjauv import _plugin

_plugin.load()

__version__ = "0.1.0"
