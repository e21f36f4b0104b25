"""Python-facing performance (issue 4): hvrs.sweep against the CLI on the default sweep, and the
Python overhead of hvrs.simulate on top of the Rust time. Run: .venv/bin/python benches/python_bench.py
(after scripts/test-python.sh has built the extension and the release CLI)."""

import os
import re
import subprocess
import sys
import tempfile
import time

import hvrs

BIN = os.environ.get("HVRS_BIN", os.path.join(os.path.dirname(__file__), "..", "target", "release", "hvrs"))


def cli_rate() -> float:
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run([BIN, "sweep", "--quiet", "--out", os.path.join(d, "s.csv")], capture_output=True, text=True, check=True)
    m = re.search(r"(\d+) configurations computed in ([0-9.]+) s", out.stdout)
    return int(m.group(1)) / float(m.group(2))


def py_rate() -> float:
    n = hvrs.sweep_info()["configs"]
    t = time.perf_counter()
    hvrs.sweep()
    return n / (time.perf_counter() - t)


def threads_ratio(rounds: int) -> None:
    """hvrs.sweep on 2 threads against 1, alternated, same process."""
    ratios = []
    for _ in range(rounds):
        t = time.perf_counter()
        hvrs.sweep(threads=1)
        one = time.perf_counter() - t
        t = time.perf_counter()
        hvrs.sweep(threads=2)
        two = time.perf_counter() - t
        ratios.append(one / two)
    print(f"hvrs.sweep default, 2 threads vs 1: {min(ratios):.2f}–{max(ratios):.2f}× over {rounds} rounds")


def dask_ratio(rounds: int) -> None:
    """The default sweep on a LocalCluster of one single-threaded worker against two."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print("dask: distributed is not installed")
        return
    import hvrs.distributed

    times = {1: [], 2: []}
    clusters = {}
    for n in (1, 2):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None)
        clusters[n] = (cluster, Client(cluster))
        hvrs.distributed.sweep(None, clusters[n][1], shards=8)  # warm the workers
    for _ in range(rounds):
        for n in (1, 2):
            t = time.perf_counter()
            hvrs.distributed.sweep(None, clusters[n][1], shards=8)
            times[n].append(time.perf_counter() - t)
    for cluster, client in clusters.values():
        client.close()
        cluster.close()
    ratios = [a / b for a, b in zip(times[1], times[2])]
    print(
        f"dask LocalCluster, default sweep in 8 shards: 1 worker {min(times[1]):.2f}–{max(times[1]):.2f} s, "
        f"2 workers {min(times[2]):.2f}–{max(times[2]):.2f} s, ratio {min(ratios):.2f}–{max(ratios):.2f}× over {rounds} rounds"
    )


def main() -> None:
    reps = 5
    cli = max(cli_rate() for _ in range(reps))
    py = max(py_rate() for _ in range(reps))
    print(f"default sweep (1728 configurations, 20 s each): CLI {cli:.0f} configs/s, hvrs.sweep {py:.0f} configs/s, ratio {py / cli:.3f}")
    for record in (False, True):
        over = []
        for _ in range(50):
            t = time.perf_counter()
            r = hvrs.simulate("paper-bench", t_end=20, record=record)
            over.append(time.perf_counter() - t - r.rust_seconds)
        over.sort()
        r = hvrs.simulate("paper-bench", t_end=20, record=record)
        print(
            f"simulate 20 s (record={record}): Rust {r.rust_seconds * 1e3:.3f} ms, Python overhead median {over[len(over) // 2] * 1e3:.3f} ms, max {over[-1] * 1e3:.3f} ms"
        )
    threads_ratio(3)
    dask_ratio(3)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
