"""What the tests need of the platform, said once: the FMUs carry linux64 binaries (the native
controller only that one), the native tests compile with gcc and inspect the binary with ldd."""

import platform
import shutil
import sys

import pytest

LINUX64 = sys.platform.startswith("linux") and platform.machine().lower() in ("x86_64", "amd64")
GCC = shutil.which("gcc")
LDD = shutil.which("ldd")

needs_linux64 = pytest.mark.skipif(not LINUX64, reason="the FMUs' binaries here are linux64 only")
needs_gcc = pytest.mark.skipif(GCC is None, reason="no gcc on PATH")
