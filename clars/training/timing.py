"""What a run costs and where it ran: wall-time timers by category, and the machine's versions
and CPU (a run's bytes are the same for the same seed on the same CPU)."""

from __future__ import annotations

import contextlib
import platform
import time
from pathlib import Path

import numpy as np
import torch


class Timers:
    """Cumulative wall time by category; ``other`` is whatever the named categories do not cover."""

    def __init__(self, names=("network", "ars")):
        self.totals = dict.fromkeys(names, 0.0)
        self.start = time.perf_counter()
        self.offset = 0.0  # time of the run before a resume

    def __call__(self, name):
        return _Timer(self.totals, name)

    @contextlib.contextmanager
    def excluded(self):
        """Time spent inside is not training time (the progress evaluations)."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.offset -= time.perf_counter() - t0

    def snapshot(self) -> dict:
        total = self.offset + time.perf_counter() - self.start
        out = {k: round(v, 4) for k, v in self.totals.items()}
        out["other"] = round(total - sum(self.totals.values()), 4)
        out["total"] = round(total, 4)
        return out

    def state_dict(self):
        return {"totals": dict(self.totals), "elapsed": self.offset + time.perf_counter() - self.start}

    def load_state_dict(self, state):
        self.totals.update(state["totals"])
        self.offset, self.start = state["elapsed"], time.perf_counter()


class _Timer:
    __slots__ = ("totals", "name", "t0")

    def __init__(self, totals, name):
        self.totals, self.name = totals, name

    def __enter__(self):
        self.t0 = time.perf_counter()

    def __exit__(self, *exc):
        self.totals[self.name] += time.perf_counter() - self.t0


def versions() -> dict:
    import gymnasium

    return {"python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__,
            "gymnasium": gymnasium.__version__, "platform": platform.platform(), "cpu": cpu_model(),
            "threads": torch.get_num_threads()}


def cpu_model() -> str:
    with contextlib.suppress(OSError):  # no /proc on macOS or Windows
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"
