"""Files written whole or not at all: write a temporary file beside the target, then
move it into place; on any error the temporary file goes and the target is untouched."""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager


@contextmanager
def atomic_path(path: str, suffix: str = ".part"):
    """Yield a temporary path in the target's folder; move it to ``path`` on success."""
    fd, tmp = tempfile.mkstemp(prefix=os.path.basename(path) + ".", suffix=suffix,
                               dir=os.path.dirname(os.path.abspath(path)))
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
