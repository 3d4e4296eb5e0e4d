"""Cached DataFrames of one run, released together on every path out of the run."""
from __future__ import annotations


class CacheScope:
    """Collects the DataFrames a run caches and unpersists all of them when the scope closes.

    Use as a context manager: ``with CacheScope() as cache: df = cache.persist(df)``; the cached
    frames are released when the block ends, whether it returns or raises.
    """

    def __init__(self):
        self._frames = []

    def persist(self, df):
        """Cache ``df`` (``DataFrame.cache``) until the scope closes; return the cached frame."""
        df = df.cache()
        self._frames.append(df)
        return df

    def release(self) -> None:
        """Unpersist every frame cached so far (newest first)."""
        while self._frames:
            self._frames.pop().unpersist()

    def __enter__(self) -> "CacheScope":
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()
