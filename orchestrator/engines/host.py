"""The host environment of a non-Python process (Ecos's CLI) that loads pythonfmu FMUs.

A pythonfmu FMU embeds CPython but does not link libpython: in a host that is not a
Python process it crashes (segmentation fault) at instantiation unless the host
process has libpython loaded already. :func:`host_environment` gives the
environment that works: ``LD_PRELOAD`` = this interpreter's shared libpython
(``sysconfig``: ``LIBDIR``/``LDLIBRARY``), and ``PYTHONHOME`` = ``sys.base_prefix``
so the embedded interpreter finds the standard library even when the host is not
next to it (pythonfmu FMUs of this project vendor everything else they need).
"""

from __future__ import annotations

import os
import sys
import sysconfig
from pathlib import Path
from typing import Dict, Mapping, Optional

from . import EngineError


def libpython_path() -> Path:
    """The shared libpython of this interpreter (what a non-Python host must preload)."""
    libdir, ldlib = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY")
    candidate = Path(libdir or "") / (ldlib or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not candidate.is_file():
        raise EngineError(
            f"this Python ({sys.executable}) has no shared libpython ({candidate} is missing or static): a "
            f"non-Python host cannot run pythonfmu FMUs with it; use a Python built with --enable-shared")
    return candidate


def host_environment(base: Optional[Mapping[str, str]] = None) -> Dict[str, str]:
    """The environment for a non-Python host process to load pythonfmu FMUs (Linux).

    ``LD_PRELOAD`` gets this interpreter's shared libpython (prepended to any already
    there) and ``PYTHONHOME`` this interpreter's ``sys.base_prefix``. PYTHONPATH is left
    as it is (the FMUs carry their own code; anything on it is seen by the FMUs).
    """
    env = dict(os.environ if base is None else base)
    lib = str(libpython_path())
    env["LD_PRELOAD"] = lib + (" " + env["LD_PRELOAD"] if env.get("LD_PRELOAD") else "")
    env["PYTHONHOME"] = sys.base_prefix
    tbb = tbb_library()
    if tbb is not None:  # the ecos program needs libtbb.so.12 too (see tbb_library)
        env["LD_LIBRARY_PATH"] = str(tbb.parent) + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
    return env



def tbb_library() -> Optional[Path]:
    """libtbb.so.12 as installed by the PyPI package ``tbb`` (under ``sys.prefix/lib``), if there.

    Ecos's library and program link libtbb.so.12. Debian's libtbb12 provides it system
    wide; without it, the ``tbb`` wheel from PyPI puts it in the environment's lib
    folder, which the dynamic linker does not search by itself.
    """
    for prefix in (sys.prefix, sys.base_prefix):
        lib = Path(prefix) / "lib" / "libtbb.so.12"
        if lib.is_file():
            return lib
    return None
