"""Sweeps across a Dask cluster: the spec is split into deterministic shards, each shard runs on a
worker with the Rust engine, and the rows come back as the same DataFrame a local sweep gives."""

from __future__ import annotations

from typing import Any, Optional


def _run_shard(spec: Optional[str], i: int, n: int, threads: Optional[int]) -> Any:
    import hvrs

    return hvrs.sweep(spec, shard=(i, n), threads=threads)


def sweep(spec: Optional[str], client: Any, shards: Optional[int] = None, threads: Optional[int] = None) -> Any:
    """Runs ``spec`` (TOML text or path; None: the default sweep) on a ``dask.distributed``
    client in ``shards`` pieces (default: 4 per worker) and returns the merged DataFrame."""
    import pandas as pd

    if spec is not None and not ("\n" in spec or "=" in spec):
        with open(spec, encoding="utf-8") as fh:
            spec = fh.read()
    if shards is None:
        shards = max(1, 4 * len(client.scheduler_info().get("workers", {})))
    if shards < 1:
        raise ValueError(f"shards = {shards} is out of range: must be ≥ 1")
    futures = [client.submit(_run_shard, spec, i, shards, threads, pure=False) for i in range(shards)]
    parts = client.gather(futures)
    reference = parts[0].attrs.get("reference") if parts else None
    df = pd.concat(parts, ignore_index=True)
    df.attrs["reference"] = reference
    return df
