"""Files written whole or not at all, and their digests (standard library only).

Every file the project writes (results, references, FMUs, packages, plots) goes through
:func:`atomic_file`: a reader never sees half a file, and a failure leaves what was there.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path


_DIGESTS = {}  # (path, inode, size, mtime_ns) -> sha256, in this process


def sha256_file(path) -> str:
    """The sha256 of a file's content, read once per process while the file is unchanged (the same
    inode, size and modification time: a file replaced, as atomic_file replaces it, is read again)."""
    path = Path(path).resolve()
    st = path.stat()
    key = (str(path), st.st_ino, st.st_size, st.st_mtime_ns)
    digest = _DIGESTS.get(key)
    if digest is None:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        digest = _DIGESTS[key] = h.hexdigest()
    return digest


@contextlib.contextmanager
def atomic_file(path):
    """A binary file that replaces ``path`` whole when the block ends, or not at all.

    Written to a temporary file in the same folder, flushed to disk, given the usual
    permissions (mkstemp's are 0600), then moved over ``path`` with os.replace; on any
    error the temporary file is removed and ``path`` is left as it was. The folder is
    created when missing.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write(path, data) -> None:
    """Write ``data`` (bytes, or text as UTF-8) to ``path`` atomically (see atomic_file)."""
    with atomic_file(path) as f:
        f.write(data.encode("utf-8") if isinstance(data, str) else data)
