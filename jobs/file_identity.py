"""What identifies a library file's content: its size and mtime (cheap), and its SHA-256 (sure).

The ingest records both for every file; the next run and ``wtsj splice`` compare them with the
file as it is now.
"""
from __future__ import annotations

import hashlib
from pathlib import Path


def file_stat(path) -> tuple[int, int]:
    """Return ``(size in bytes, mtime in ns)`` of a file, or ``(-1, -1)`` if it cannot be read."""
    try:
        st = Path(path).stat()
    except OSError:
        return -1, -1
    return int(st.st_size), int(st.st_mtime_ns)


def file_sha256(path) -> str | None:
    """Return the SHA-256 hex digest of a file's content, or None if it cannot be read."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                digest.update(chunk)
    except OSError:
        return None
    return digest.hexdigest()
