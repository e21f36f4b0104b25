"""A user's design study, type-checked with ``mypy --strict`` by the test suite: a single run,
the default sweep as an xarray Dataset, design points through the batched engine, and the
optimiser's front."""

from typing import Dict

import numpy as np

import hvrs


def comfort_of(k_h: float, c_h: float) -> float:
    """σ z̈_s (m/s²) of the paper's bench set with an HVRS of stiffness k_h and damping c_h."""
    run: hvrs.Run = hvrs.simulate("paper-bench", t_end=2.0, k_h=k_h, c_h=c_h, record=False)
    return float(run.metrics["rms_body_acc"])


def stiffness_scan() -> Dict[float, float]:
    """σ z̈_s against k_h through one batched evaluation."""
    k = np.geomspace(1e4, 1.2e5, 8)
    rows = hvrs.evaluate({"preset": "paper-bench", "t_end": 2.0}, {"k_h": k})
    return {float(a): float(b) for a, b in zip(k, rows["rms_body_acc"])}


def best_designs() -> int:
    """How many designs the default problem's front holds."""
    result: hvrs.Optimization = hvrs.optimize()
    return len(result.front)


if __name__ == "__main__":
    print(comfort_of(40000.0, 600.0))
    print(stiffness_scan())
    print(best_designs())
    try:
        hvrs.simulate("paper-bench", k_h=-1.0)
    except hvrs.ConfigError as e:
        print("refused:", e)
