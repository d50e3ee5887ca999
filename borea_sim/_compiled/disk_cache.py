"""A small on-disk memo for slow, pure design computations (start-up of ``borea sim``, issue 9 §8).

The lifted predictor gains (a least-squares solve that needs ``scipy.optimize``, ~0.3 s with its import)
and the predictors' error covariance (``scipy.linalg``) are pure functions of a few configuration
numbers. :func:`memo` stores their results as JSON under a digest of

* the function's name and the *source files* of the code it runs (their bytes, so any edit of those
  modules invalidates the entry without a hand-kept version number),
* the arguments (``repr``: exact for floats), and the numpy / scipy versions.

Floats go through JSON with ``repr``, which round-trips every double exactly, so a cached result is
bit-for-bit the computed one. The cache is an optimisation only: a missing, unreadable, corrupt or
unwritable cache directory means the value is computed (and, if possible, stored) as before; nothing is
ever raised from here.

Location: ``$BOREA_CACHE_DIR`` if set (``off`` disables the cache), else ``$XDG_CACHE_HOME/borea``, else
``~/.cache/borea``.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterable
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = ["cache_dir", "memo"]

_OFF = ("off", "0", "no", "false", "none")

#: values already read or computed in this process, by (name, repr(args), sources, cache dir)
_MEMORY: dict[tuple[str, str, tuple[str, ...], str], Any] = {}


def cache_dir() -> Path | None:
    """The cache directory (not created here), or None when switched off."""
    env = os.environ.get("BOREA_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in _OFF or not env.strip() else Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    try:
        base = Path(xdg) if xdg else Path.home() / ".cache"
    except RuntimeError:  # no home directory to be found: no cache
        return None
    return base / "borea"


@lru_cache(maxsize=1)
def _versions() -> str:
    import importlib.util

    import numpy

    try:  # scipy's own version.py (version and git revision), found without importing scipy or
        # importlib.metadata (~35 ms of a `borea sim` start-up)
        spec = importlib.util.find_spec("scipy")
        assert spec is not None and spec.origin is not None
        scipy_v = hashlib.sha256(Path(spec.origin).with_name("version.py").read_bytes()).hexdigest()[:16]
    except Exception:  # scipy missing: the computation will fail on its own, the key does not matter
        scipy_v = "?"
    return f"numpy {numpy.__version__} scipy {scipy_v}"


def _digest(name: str, sources: Iterable[str | Path], args: str) -> str:
    h = hashlib.sha256()
    h.update(name.encode())
    for src in sources:
        h.update(Path(src).read_bytes())
    h.update(_versions().encode())
    h.update(args.encode())
    return h.hexdigest()[:32]


def memo(name: str, args: tuple[Any, ...], compute: Callable[[], Any], *,
         sources: Iterable[str | Path] = (), check: Callable[[Any], bool] | None = None) -> Any:
    """``compute()``, or its stored JSON value for ``(name, args, sources)``.

    ``sources`` are the module files whose code ``compute`` runs (typically ``__file__`` of the caller
    and of the modules it calls into).

    ``compute`` must return a JSON value (lists, floats, ...); ``check`` (optional) validates a value
    read from disk (False: recompute). ``args`` must have an exact ``repr`` (numbers, strings, tuples).
    The value is also kept in memory for the process (callers must not mutate it).
    """
    root = cache_dir()
    if root is None:
        return compute()
    mem_key = (name, repr(args), tuple(str(s) for s in sources), str(root))
    if mem_key in _MEMORY:
        return _MEMORY[mem_key]
    value = _memo_disk(root, name, args, compute, sources, check)
    _MEMORY[mem_key] = value
    return value


def _memo_disk(root: Path, name: str, args: tuple[Any, ...], compute: Callable[[], Any],
               sources: Iterable[str | Path], check: Callable[[Any], bool] | None) -> Any:
    try:
        path = root / f"{name}-{_digest(name, sources, repr(args))}.json"
    except OSError:  # a source file unreadable (zipped install?): no cache
        return compute()
    try:
        with open(path, encoding="utf-8") as fh:
            stored = json.load(fh)
        if stored.get("args") == repr(args) and (check is None or check(stored["value"])):
            return stored["value"]
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass  # missing or corrupt: compute it
    value = compute()
    import tempfile  # only on a miss (with shutil, random, bz2, lzma: ~5 ms of start-up otherwise)

    try:
        root.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=root, prefix=f".{name}-", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump({"args": repr(args), "value": value}, fh)
            os.replace(tmp, path)  # atomic: a concurrent reader sees the old file or the new one
        except BaseException:
            os.unlink(tmp)
            raise
    except (OSError, TypeError, ValueError):
        pass  # unwritable (read-only home, full disk): the value is still returned
    return value
