"""Loop statistics for a periodic task: achieved rate, lateness and execution time.

Pure (no rclpy): nodes feed it timestamps and report it on /diagnostics, as ros2_control's
controller manager reports ``periodicity`` and ``execution_time``. Benchmarks reuse it.
"""
from __future__ import annotations

import gc
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np


@dataclass
class RunningStats:
    """Mean / max / count of a scalar stream (Welford), O(1) memory."""
    n: int = 0
    mean: float = 0.0
    _m2: float = 0.0
    max: float = -math.inf
    min: float = math.inf

    def add(self, x: float) -> None:
        self.n += 1
        d = x - self.mean
        self.mean += d / self.n
        self._m2 += d * (x - self.mean)
        self.max = max(self.max, x)
        self.min = min(self.min, x)

    @property
    def std(self) -> float:
        return math.sqrt(self._m2 / (self.n - 1)) if self.n > 1 else 0.0

    def reset(self) -> None:
        self.__init__()


@dataclass
class LoopStats:
    """Statistics of a loop with nominal period ``period`` (s).

    ``tick(start, end)`` records one iteration that started at ``start`` and finished at ``end``
    (seconds, any monotonic clock). Lateness = start − (previous start + period), clipped at 0;
    a tick later than ``late_factor × period`` counts as a missed deadline.
    """
    period: float
    late_factor: float = 1.5
    periods: RunningStats = field(default_factory=RunningStats)
    lateness: RunningStats = field(default_factory=RunningStats)
    exec_time: RunningStats = field(default_factory=RunningStats)
    missed: int = 0
    ticks: int = 0
    _last_start: float | None = None

    def __post_init__(self):
        if not (self.period > 0 and math.isfinite(self.period)):
            raise ValueError(f"LoopStats: period must be a positive finite number, got {self.period}")

    def tick(self, start: float, end: float) -> None:
        self.ticks += 1
        if self._last_start is not None:
            dt = start - self._last_start
            self.periods.add(dt)
            self.lateness.add(max(0.0, dt - self.period))
            if dt > self.late_factor * self.period:
                self.missed += 1
        self._last_start = start
        self.exec_time.add(end - start)

    @property
    def rate(self) -> float:
        """Achieved rate (Hz) from the mean period."""
        return 1.0 / self.periods.mean if self.periods.n and self.periods.mean > 0 else 0.0

    def summary(self) -> dict[str, float]:
        return {
            "nominal_rate_hz": 1.0 / self.period,
            "achieved_rate_hz": self.rate,
            "ticks": float(self.ticks),
            "missed_deadlines": float(self.missed),
            "lateness_mean_ms": 1e3 * self.lateness.mean,
            "lateness_max_ms": 1e3 * (self.lateness.max if self.lateness.n else 0.0),
            "exec_time_mean_us": 1e6 * self.exec_time.mean,
            "exec_time_max_us": 1e6 * (self.exec_time.max if self.exec_time.n else 0.0),
        }

    def reset_window(self) -> None:
        """Start a new reporting window (keeps the last start so periods stay continuous)."""
        last = self._last_start
        self.periods.reset(); self.lateness.reset(); self.exec_time.reset()
        self.missed = 0
        self.ticks = 0
        self._last_start = last


class Histogram:
    """Counts of a non-negative scalar stream (e.g. latencies in s) in ``n`` bins of width
    ``resolution`` (the last bin holds everything beyond): O(1) per sample and O(n) memory, so a
    real-time loop can record every sample of a whole run and report its percentiles at any
    time without copying or sorting the samples."""

    def __init__(self, resolution: float = 1e-6, n: int = 100_000):
        if not (resolution > 0 and math.isfinite(resolution)) or n < 2:
            raise ValueError(f"Histogram: resolution must be positive and finite and n >= 2, got "
                             f"{resolution!r}, {n!r}")
        self.resolution, self.counts, self.n = resolution, np.zeros(int(n), dtype=np.int64), 0

    def add(self, x: float) -> None:
        i = int(x / self.resolution) if x > 0 else 0
        self.counts[i if i < self.counts.size else -1] += 1
        self.n += 1

    def percentile(self, q: float) -> float:
        """The q-th percentile (0-100), as the upper edge of the bin that holds it (so it is at
        most one resolution above the exact order statistic); nan when empty."""
        return self.percentiles((q,))[0]

    def percentiles(self, qs) -> list[float]:
        """:meth:`percentile` of each q in ``qs``, with one pass over the counts for all."""
        for q in qs:
            if not 0.0 <= q <= 100.0:
                raise ValueError(f"Histogram.percentile: q must be in [0, 100], got {q!r}")
        if self.n == 0:
            return [math.nan for _ in qs]
        cum = np.cumsum(self.counts)
        ranks = [max(1, math.ceil(q / 100.0 * self.n)) for q in qs]
        return [(int(i) + 1) * self.resolution for i in np.searchsorted(cum, ranks)]


class PacedCollector:
    """Python's cyclic garbage collector, run by a real-time loop at moments it chooses.

    The automatic collector starts whenever allocations pass a threshold, in whichever thread
    allocates, holding the interpreter lock: in an rclpy + scipy + Pinocchio process (~90 k
    tracked objects) a generation-1 pass took ~1 ms and a full one ~16 ms here, each a late tick
    of a 1 kHz loop. :meth:`start` (once the set-up is done) collects once, freezes every object
    that exists by then into the permanent generation (``gc.freeze``: never scanned again) and
    turns the automatic collector off, for the whole process; :meth:`collect_if_due`, called by
    the loop in a step with time to spare, then runs a full collection of what was allocated
    since — small, as the control loop's arrays and messages are freed by reference counting
    and leave little cyclic garbage — at most once per ``period`` seconds. :meth:`stop` turns the
    automatic collector back on (measured in the real-time tree: passes of 20–60 µs, no object
    collected in 8 s). ``passes`` records each pass's duration (s)."""

    def __init__(self, period: float = 0.5):
        if not (period > 0 and math.isfinite(period)):
            raise ValueError(f"PacedCollector: period must be a positive finite number, got {period!r}")
        self.period = period
        self.passes = RunningStats()
        self.collected = 0
        self._last: float | None = None

    def start(self, now: float) -> None:
        gc.collect()
        gc.freeze()
        gc.disable()
        self._last = now

    def collect_if_due(self, now: float) -> bool:
        """Run one full collection if ``period`` has passed since the last (``now``: seconds,
        a monotonic clock); True if it ran."""
        if self._last is None or now - self._last < self.period:
            return False
        t0 = time.perf_counter()
        self.collected += gc.collect()
        self.passes.add(time.perf_counter() - t0)
        self._last = now
        return True

    def stop(self) -> None:
        """Undo :meth:`start`: the frozen objects back in the oldest generation, the automatic
        collector on."""
        if self._last is not None:
            gc.unfreeze()
            gc.enable()
            self._last = None


class DeadlinePacer:
    """Absolute deadlines for a periodic loop: the n-th :meth:`wait` returns at
    ``start + n·period`` (no drift: a late iteration is caught up by shorter sleeps after it).
    A loop that falls behind by more than ``resync_periods`` periods (a machine stall) restarts
    its schedule from that moment instead of running the missed iterations back to back;
    ``overruns`` counts those restarts. ``clock``/``sleep`` default to ``time.perf_counter`` and
    ``time.sleep`` (injectable for tests)."""

    def __init__(self, period: float, start: float, resync_periods: float = 50.0,
                 clock=time.perf_counter, sleep=time.sleep):
        if not (period > 0 and math.isfinite(period)):
            raise ValueError(f"DeadlinePacer: period must be a positive finite number, got {period!r}")
        self.period = period
        self.resync_periods = resync_periods
        self.overruns = 0
        self._base, self._n = start, 0
        self._clock, self._sleep = clock, sleep

    def wait(self) -> tuple[float, float]:
        """Sleep until the next deadline; returns (wake-up time, lateness ≥ 0 against the deadline)."""
        self._n += 1
        deadline = self._base + self._n * self.period
        now = self._clock()
        if deadline > now:
            self._sleep(deadline - now)
        woke = self._clock()
        late = woke - deadline
        if late > self.resync_periods * self.period:
            self.overruns += 1
            self._base, self._n = woke, 0
        return woke, max(0.0, late)


def steal_seconds() -> float:
    """CPU seconds the hypervisor has taken from this (virtual) machine since boot, summed over
    its CPUs (/proc/stat's steal column; nan where there is none): on a VM, late real-time ticks
    follow it."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")
