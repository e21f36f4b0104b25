"""An hvrs optimisation problem for pymoo (optional: ``pip install pymoo``).

The problem is the TOML ``hvrs optimize`` takes (``None``: the embedded default). pymoo
searches the unit cube [0, 1]^d, as hvrs's own optimisers do: a log-scale variable is
uniform in its logarithm there, an integer or a choice of values is a cell of it.
:meth:`Problem.decode` gives the design values of positions. Each call of ``_evaluate`` is one
batch through the engine (SIMD lanes, all threads, GIL released). Objectives to maximise
are negated (pymoo minimises); constraints are ``value - bound <= 0`` (or ``bound - value``);
a run that fails is infeasible with a large finite penalty.

>>> from pymoo.algorithms.moo.nsga2 import NSGA2
>>> from pymoo.optimize import minimize
>>> problem = hvrs.pymoo.Problem()
>>> res = minimize(problem, NSGA2(pop_size=40), ("n_gen", 5), seed=1)
>>> problem.decode(res.X).head()
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional

import numpy as np

try:
    from pymoo.core.problem import Problem as _PymooProblem
except ImportError as e:  # pragma: no cover - exercised only without pymoo
    raise ImportError("hvrs.pymoo needs pymoo: pip install pymoo") from e

from . import _core
from . import _spec_text

__all__ = ["Problem", "PENALTY"]

#: What a failed run's objectives and constraints become (pymoo needs finite numbers).
PENALTY: float = 1e30


class Problem(_PymooProblem):  # type: ignore[misc]
    """An hvrs problem (TOML text or a path) as a vectorised pymoo problem on [0, 1]^d."""

    def __init__(self, spec: Optional[str] = None, *, threads: Optional[int] = None, **kwargs: Any) -> None:
        self.spec = _spec_text(spec)
        self.threads = threads
        self.info: Dict[str, Any] = _core.problem_info(self.spec)
        #: The rows of every batch evaluated, in order (DataFrames).
        self.batches: List[Any] = []
        super().__init__(
            n_var=len(self.info["variables"]),
            n_obj=len(self.info["objectives"]),
            n_ieq_constr=len(self.info["constraints"]),
            xl=0.0,
            xu=1.0,
            **kwargs,
        )

    def _evaluate(self, x: np.ndarray, out: Dict[str, Any], *args: Any, **kwargs: Any) -> None:
        from . import _frame

        pos = np.clip(np.ascontiguousarray(np.atleast_2d(x), dtype=np.float64), 0.0, 1.0)
        r = _core.problem_evaluate(pos, self.spec, self.threads)
        f = np.where(np.isfinite(r["F"]), r["F"], PENALTY)
        out["F"] = f
        if self.n_ieq_constr:
            out["G"] = np.where(np.isfinite(r["G"]), r["G"], PENALTY)
        self.batches.append(_frame(r["rows"], True))

    def decode(self, x: np.ndarray) -> Any:
        """The design values (a DataFrame, one column per variable) at positions ``x``."""
        import pandas as pd

        pos = np.clip(np.ascontiguousarray(np.atleast_2d(x), dtype=np.float64), 0.0, 1.0)
        return pd.DataFrame(_core.problem_decode(pos, self.spec))
