"""The digest of the ``borea_sim`` sources: what the AOT extension and numba's cache are keyed on."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

__all__ = ["source_digest"]


def source_digest(root: Path | None = None) -> str:
    """SHA-256 of every source file under ``root`` (default: the ``borea_sim`` package; path and bytes)
    and of numpy's version; ~2 ms.

    The AOT extension stores the digest of the sources it was built from; a different digest now means
    some source changed since, and the extension is not used. Every file, not only those with kernels:
    a kernel compiles in the constants and the functions it reaches in other modules (a layout index, a
    plain function another module wraps with :func:`njit`), and numba would not say which.
    """
    root = Path(__file__).resolve().parent.parent if root is None else root
    h = hashlib.sha256(np.__version__.encode())
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
        for name in sorted(filenames):
            if name.endswith(".py"):
                path = Path(dirpath, name)
                h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()
