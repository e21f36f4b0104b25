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
    sys.stdout.flush()


if __name__ == "__main__":
    main()
