"""Where trials run: inline (one worker), a local process pool, or a Dask distributed cluster.

All three take submit(fn, *args) -> handle and wait_any(handles) -> finished handles, and
handle.result() re-raises a worker's exception. Dask workers must see the same paths as the
tuner (logs, ground truth, the study directory): a shared file system.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import re
import time
from collections.abc import Callable
from typing import Any

from ..errors import InputError


class _Done:
    """A finished inline call, shaped like a future."""

    def __init__(self, fn: Callable[..., Any], args: tuple[Any, ...]):
        try:
            self._value, self._exc = fn(*args), None
        except Exception as exc:  # noqa: BLE001 - handed back through result()
            self._value, self._exc = None, exc

    def result(self) -> Any:
        if self._exc is not None:
            raise self._exc
        return self._value


class InlinePool:
    slots = 1
    description = "inline"

    def submit(self, fn: Callable[..., Any], *args: Any) -> _Done:
        return _Done(fn, args)

    def wait_any(self, handles: list[Any]) -> list[Any]:
        return list(handles)

    def close(self) -> None:
        pass


class ProcessPool:
    def __init__(self, workers: int):
        self.slots = workers
        self.description = f"{workers} local processes"
        # spawn: the tuner holds threads (progress bar, BLAS); forking those is unsafe
        self._ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))

    def submit(self, fn: Callable[..., Any], *args: Any) -> cf.Future:
        return self._ex.submit(fn, *args)

    def wait_any(self, handles: list[Any]) -> list[Any]:
        done, _ = cf.wait(handles, return_when=cf.FIRST_COMPLETED)
        return list(done)

    def close(self) -> None:
        self._ex.shutdown(wait=True, cancel_futures=True)


class DaskPool:
    def __init__(self, address: str):
        if not re.fullmatch(r"(tcp|tls|inproc|ucx)://[^\s:/]+(:\d+)?", address):
            raise InputError(f"--scheduler {address!r}: expected an address like tcp://HOST:8786")
        try:
            import distributed
        except ImportError as exc:
            raise InputError("--scheduler needs Dask: pip install 'rangeslam[dask]'") from exc
        self._distributed = distributed
        try:
            self._client = distributed.Client(address, timeout=20, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc
        n = len(self._client.scheduler_info(n_workers=-1).get("workers", {}))
        if n == 0:
            raise InputError(f"the Dask scheduler at {address} has no workers")
        threads = sum(w.get("nthreads", 1) for w in self._client.scheduler_info(n_workers=-1)["workers"].values())
        self.slots = max(1, threads)
        self.description = f"Dask at {address} ({n} workers, {threads} threads)"

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self._client.submit(fn, *args, pure=False)

    def wait_any(self, handles: list[Any]) -> list[Any]:
        # polled: distributed.wait() looks for a default client, and this one is private
        while True:
            done = [h for h in handles if h.done()]
            if done:
                return done
            time.sleep(0.05)

    def close(self) -> None:
        self._client.close()


def make_pool(workers: int = 1, scheduler: str | None = None) -> InlinePool | ProcessPool | DaskPool:
    if scheduler:
        return DaskPool(scheduler)
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    return InlinePool() if workers == 1 else ProcessPool(workers)
