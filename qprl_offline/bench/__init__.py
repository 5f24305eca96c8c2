"""The benchmark: every method on every dataset under one budget, and the paper-style tables.

``qprl bench --suite eval/suites/pointmaze.yaml`` reads a suite (:mod:`.suite`), trains and
evaluates each (method, dataset, seed) run in its own single-threaded subprocess
(:mod:`.runner`), and rebuilds the tables, ``results.json`` and figures from whatever runs have
finished (:mod:`.tables`).
"""

from __future__ import annotations

from qprl_offline.bench.suite import RunSpec, Suite, load_suite, parse_suite

__all__ = ["RunSpec", "Suite", "load_suite", "parse_suite"]
