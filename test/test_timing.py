"""grasp_control.timing: loop statistics and the latency histogram, against numpy oracles."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from grasp_control.timing import Histogram, LoopStats, PacedCollector, RunningStats


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(min_value=0.0, max_value=0.05, allow_nan=False), min_size=1, max_size=400),
       st.sampled_from([0.0, 1.0, 50.0, 90.0, 99.0, 100.0]))
def test_histogram_percentile_is_the_order_statistic_to_one_bin(xs, q):
    h = Histogram(resolution=1e-6, n=100_000)
    for x in xs:
        h.add(x)
    # oracle: the nearest-rank order statistic of the samples
    exact = float(np.percentile(xs, q, method="inverted_cdf"))
    got = h.percentile(q)
    assert h.n == len(xs)
    assert exact <= got + 1e-12 and got <= exact + 1e-6 + 1e-12, (exact, got)
    assert h.percentiles((q, 50.0)) == [got, h.percentile(50.0)]   # one pass, the same figures


def test_histogram_overflow_bin_and_errors():
    h = Histogram(resolution=1e-3, n=10)         # 0 .. 10 ms, beyond in the last bin
    for x in (0.0005, 0.0015, 5.0):
        h.add(x)
    assert h.percentile(100) == pytest.approx(0.010)   # the overflow bin's upper edge
    assert h.percentile(0) == pytest.approx(0.001)
    assert math.isnan(Histogram().percentile(50))
    with pytest.raises(ValueError, match="q must be in"):
        h.percentile(101)
    with pytest.raises(ValueError, match="resolution"):
        Histogram(resolution=0.0)


def test_running_stats_match_numpy():
    rng = np.random.default_rng(3)
    xs = rng.normal(2.0, 0.5, 1000)
    r = RunningStats()
    for x in xs:
        r.add(float(x))
    assert r.mean == pytest.approx(xs.mean(), rel=1e-12)
    assert r.std == pytest.approx(xs.std(ddof=1), rel=1e-9)
    assert (r.min, r.max) == (xs.min(), xs.max())


def test_loop_stats_counts_missed_deadlines_and_rate():
    s = LoopStats(period=1e-3)
    starts = [0.0, 1e-3, 2e-3, 3.6e-3, 4.6e-3, 6.2e-3]  # two periods of 1.6 ms > 1.5 T
    for t in starts:
        s.tick(t, t + 1e-4)
    assert s.missed == 2
    assert s.rate == pytest.approx(1.0 / np.mean(np.diff(starts)))
    assert s.summary()["exec_time_mean_us"] == pytest.approx(100.0)
    s.reset_window()
    s.tick(7.2e-3, 7.3e-3)                      # the period across the window boundary counts
    assert s.ticks == 1 and s.periods.n == 1 and s.missed == 0


def test_paced_collector_turns_the_automatic_collector_off_and_collects_on_its_own_schedule():
    import gc
    import weakref

    class Node:
        pass
    assert gc.isenabled()
    pc = PacedCollector(period=0.5)
    pc.start(now=10.0)
    try:
        assert not gc.isenabled()
        assert gc.get_freeze_count() > 0           # the start-up heap is out of the collector's way
        # a reference cycle: only the cyclic collector frees it, and only when the loop says so
        a, b = Node(), Node()
        a.other, b.other = b, a
        gone = weakref.ref(a)
        del a, b
        for _ in range(200_000):                   # well past the automatic thresholds
            [0]
        assert gone() is not None
        assert not pc.collect_if_due(now=10.4)     # the period has not passed
        assert gone() is not None and pc.passes.n == 0
        assert pc.collect_if_due(now=10.5)
        assert gone() is None and pc.passes.n == 1 and pc.collected >= 2
        assert not pc.collect_if_due(now=10.9) and pc.collect_if_due(now=11.0)
    finally:
        pc.stop()
    assert gc.isenabled() and gc.get_freeze_count() == 0
    with pytest.raises(ValueError, match="period"):
        PacedCollector(period=0.0)


def test_deadline_pacer_keeps_absolute_deadlines_and_restarts_after_a_stall():
    """Oracle: deadlines start + n·T computed by hand on a fake clock."""
    from grasp_control.timing import DeadlinePacer
    clock = [10.0]
    slept = []

    def sleep(s):
        slept.append(s)
        clock[0] += s
    p = DeadlinePacer(0.001, 10.0, resync_periods=50, clock=lambda: clock[0], sleep=sleep)
    woke, late = p.wait()
    assert woke == pytest.approx(10.001) and late == pytest.approx(0.0)
    clock[0] += 0.0015                     # an iteration 0.5 ms too long: no sleep, late 0.5 ms
    woke, late = p.wait()
    assert woke == pytest.approx(10.0025) and late == pytest.approx(0.0005) and len(slept) == 1
    woke, late = p.wait()                  # caught up: the next deadline is still start + 3 T
    assert woke == pytest.approx(10.003) and late == pytest.approx(0.0)
    clock[0] += 0.2                        # a stall of 200 periods: schedule restarted from the wake-up
    woke, late = p.wait()
    assert late == pytest.approx(0.2 - 0.001) and p.overruns == 1
    woke2, late2 = p.wait()
    assert woke2 == pytest.approx(woke + 0.001) and late2 == pytest.approx(0.0)
    with pytest.raises(ValueError, match="period"):
        DeadlinePacer(0.0, 0.0)
