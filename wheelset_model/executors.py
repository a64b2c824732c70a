"""Executors for sweeps: serial, local processes, or a dask.distributed cluster.

Every executor exposes ``map(fn, iterable)`` returning results in order, so the
same sweep code runs on all three and gives identical results.
"""

from __future__ import annotations

import contextlib

from .errors import WheelsetError


class _Serial:
    def map(self, fn, it):
        return map(fn, it)


class _Dask:
    def __init__(self, client):
        self.client = client

    def map(self, fn, it):
        futures = self.client.map(fn, list(it), pure=False)
        return (f.result() for f in futures)


@contextlib.contextmanager
def make_executor(workers: int = 1, scheduler: str | None = None):
    """``workers`` local processes (1: serial) or a dask scheduler address.

    Raises
    ------
    WheelsetError
        For ``workers < 1`` or a scheduler without the ``dask`` extra installed.
    """
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise WheelsetError(["--scheduler needs dask.distributed: pip install 'wheelset[dask]'"],
                                "executor") from None
        client = Client(scheduler)
        try:
            yield _Dask(client)
        finally:
            client.close()
        return
    if not (isinstance(workers, int) and workers >= 1):
        raise WheelsetError([f"workers = {workers!r}: must be an integer >= 1"], "executor")
    if workers == 1:
        yield _Serial()
        return
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers) as ex:
        yield ex
