"""Wall-clock and CPU timing of LeafSystem callbacks, reported per system name.

Every project LeafSystem wraps its callbacks with `timed(name)`; the report's `timing`
section and apps/bench.py read `timing_summary()`. This is instrumentation of the process
(like a profiler), not state of any system, so it lives in one registry per process.
"""

import collections
import functools
import time

import numpy as np

_SAMPLES = collections.defaultdict(list)
_CPU_SECONDS = collections.defaultdict(float)
_NESTED_CPU = []
"""Per timed call in progress (innermost last): the CPU seconds of the timed calls inside it
so far (a sensor output computed while the estimator reads it)."""


def timed(name: str):
    """Decorator recording each call's wall duration (the whole call) and adding its own CPU
    time (this thread's, less that of the timed calls made inside it) under `name`, so the
    names' CPU times add up without counting anything twice."""

    def decorate(callback):
        samples = _SAMPLES[name]

        @functools.wraps(callback)
        def wrapper(*args, **kwargs):
            start, cpu_start = time.perf_counter(), time.thread_time()
            _NESTED_CPU.append(0.0)
            try:
                return callback(*args, **kwargs)
            finally:
                cpu = time.thread_time() - cpu_start
                samples.append(time.perf_counter() - start)
                _CPU_SECONDS[name] += cpu - _NESTED_CPU.pop()
                if _NESTED_CPU:
                    _NESTED_CPU[-1] += cpu

        return wrapper

    return decorate


def reset_timing():
    for samples in _SAMPLES.values():
        samples.clear()
    _CPU_SECONDS.clear()


def timing_summary() -> dict:
    """{name: {count, median_ms, p99_ms, total_s, cpu_s}} for every name with samples
    (median_ms, p99_ms and total_s wall time of the whole calls; cpu_s this thread's CPU
    time in the calls less the timed calls inside them)."""
    summary = {}
    for name, samples in sorted(_SAMPLES.items()):
        if not samples:
            continue
        values = np.asarray(samples)
        summary[name] = {
            "count": int(values.size),
            "median_ms": float(np.median(values) * 1e3),
            "p99_ms": float(np.percentile(values, 99) * 1e3),
            "total_s": float(values.sum()),
            "cpu_s": float(_CPU_SECONDS[name]),
        }
    return summary
