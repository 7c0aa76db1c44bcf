"""Allocation of a per-step call, measured the same way by every hot-path test.

``best_traced_window(step, calls=1000, windows=3)``: ``step()`` is called ``calls`` times in each of
``windows`` traced windows (after the caller's warm-up); returns the smallest (bytes left behind,
traced peak) over the windows, each relative to the window's start.  The best of several windows: a
one-time event elsewhere in the process (a cache filled, a collection) lands in one window only.
"""
import tracemalloc


def best_traced_window(step, *, calls: int = 1000, windows: int = 3) -> tuple[int, int, list]:
    """(bytes left, peak bytes, every window's (left, peak)) of ``calls`` calls of ``step``."""
    out = []
    tracemalloc.start()
    try:
        for _ in range(windows):
            tracemalloc.reset_peak()
            cur0, _ = tracemalloc.get_traced_memory()
            for _ in range(calls):
                step()
            cur, peak = tracemalloc.get_traced_memory()
            out.append((cur - cur0, peak - cur0))
    finally:
        tracemalloc.stop()
    return min(w[0] for w in out), min(w[1] for w in out), out
