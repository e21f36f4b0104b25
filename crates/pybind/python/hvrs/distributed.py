"""Sweeps across a Dask cluster: the spec is split into deterministic shards, each shard runs on a
worker with the Rust engine, and the rows come back as the same DataFrame a local sweep gives."""

from __future__ import annotations

from typing import Any, Optional


def _worker_threads() -> Optional[int]:
    """The threads Dask gave the worker this runs on (None outside a worker)."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    state = getattr(worker, "state", None)
    n = getattr(state, "nthreads", None) or getattr(worker, "nthreads", None)
    return int(n) if n else None


def _run_shard(spec: Optional[str], i: int, n: int, threads: Optional[int]) -> Any:
    import hvrs

    # A worker's engine uses the threads Dask allotted it, not every core of the machine:
    # several single-threaded workers on one machine then share it instead of fighting.
    return hvrs.sweep(spec, shard=(i, n), threads=threads or _worker_threads())


def sweep(spec: Optional[str], client: Any, shards: Optional[int] = None, threads: Optional[int] = None) -> Any:
    """Runs ``spec`` (TOML text or path; None: the default sweep) on a ``dask.distributed``
    client in ``shards`` pieces (default: 4 per worker) and returns the merged DataFrame, the
    same as a local :func:`hvrs.sweep`. Each worker runs its shards on the threads Dask gave
    it (``threads`` overrides).

    >>> from dask.distributed import Client, LocalCluster
    >>> df = hvrs.distributed.sweep(None, Client(LocalCluster(n_workers=2, threads_per_worker=1)))
    """
    import pandas as pd

    import hvrs

    # Read here, as a local sweep reads it (a path or PathLike, at most 4 MB): the workers
    # need not see the client's files.
    spec = hvrs._spec_text(spec)
    if shards is None:
        shards = max(1, 4 * len(client.scheduler_info().get("workers", {})))
    shards = hvrs._whole("shards", shards, 1, 1 << 32)
    futures = [client.submit(_run_shard, spec, i, shards, threads, pure=False) for i in range(shards)]
    parts = client.gather(futures)
    attrs = dict(parts[0].attrs) if parts else {}
    df = pd.concat(parts, ignore_index=True)
    df.attrs.update(attrs)
    return df
