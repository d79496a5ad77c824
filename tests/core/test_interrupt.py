"""Ctrl-C: every long call raises KeyboardInterrupt soon after SIGINT, and returns nothing.

Each test delivers SIGINT from a timer thread while a call runs that would take far longer than the
latency bound uninterrupted, and measures the time from the signal to the KeyboardInterrupt. The bound
is the issue's: 2 s, a latency contract, not a benchmark (the measured latencies are 10–50 ms in the
Rust loops and one IPOPT iteration, ~0.1 s, in the NLP). A call that ignored the signal would raise
only when it ended (Python runs the handler then), seconds later, so every test can fail.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
import tofly
from tofly.batch import MAX_ROWS
from tofly.nlp import NlpSettings, solve_waypoint_nlp

#: Largest time from SIGINT to KeyboardInterrupt, s: the issue's bound.
LATENCY = 2.0


class SigintTimer:
    """Delivers SIGINT to the process ``delay`` seconds after :meth:`start`, from a timer thread."""

    def __init__(self, delay: float) -> None:
        self.fired_at: float | None = None  # perf_counter() when the signal was sent
        self._timer = threading.Timer(delay, self._fire)

    def _fire(self) -> None:
        self.fired_at = time.perf_counter()
        signal.raise_signal(signal.SIGINT)

    def start(self) -> None:
        if not self._timer.is_alive() and self.fired_at is None:
            self._timer.start()

    def stop(self) -> None:
        self._timer.cancel()
        if self._timer.is_alive():
            self._timer.join()

    def latency(self) -> float:
        """Seconds since the signal; fails the test if it was never sent."""
        assert self.fired_at is not None, "SIGINT was never sent"
        return time.perf_counter() - self.fired_at


@contextmanager
def sigint_after(delay: float) -> Iterator[SigintTimer]:
    timer = SigintTimer(delay)
    timer.start()
    try:
        yield timer
    finally:
        timer.stop()


def random_walk(n: int, seed: int) -> np.ndarray:
    """Legs of up to 20 m per axis, as in benches/bench_optimal_scaling.py."""
    return np.cumsum(np.random.default_rng(seed).uniform(-20.0, 20.0, (n, 3)), axis=0)


def test_steer_many_without_a_progress_callback_stops_on_ctrl_c():
    # A loop-back problem (7 µs a solve on two loaded cores here), the same in every row: broadcast
    # arrays cost no memory however many rows.
    row = ((0.0, 0.0, 0.0), (20.0, 0.0, 0.0), (1.0, 1.0, 1.0), (-20.0, 0.0, 0.0))

    def arrays(b: int) -> list[np.ndarray]:
        return [np.broadcast_to(np.array(x), (b, 3)) for x in row]

    probe = 20_000
    t0 = time.perf_counter()
    tofly.steer_many(*arrays(probe), accel_max=12.0)
    per_row = (time.perf_counter() - t0) / probe
    # 4e6 rows as in the issue (~30 s here), more on a machine fast enough to finish them in 10 s.
    b = min(MAX_ROWS, max(4_000_000, int(10.0 / per_row)))
    if b * per_row < 3.0 * LATENCY:
        pytest.skip(f"{MAX_ROWS} rows take only {b * per_row:.1f} s here: too fast to time an interrupt")
    with sigint_after(0.5) as sig, pytest.raises(KeyboardInterrupt):
        tofly.steer_many(*arrays(b), accel_max=12.0)
    latency = sig.latency()
    assert latency < LATENCY, f"KeyboardInterrupt {latency:.2f} s after SIGINT ({b} rows)"


def test_plan_stops_on_ctrl_c_in_the_rust_optimiser():
    # 10,000 waypoints (tofly.plan's bound) of a random walk: the Newton runs take ~20 s here.
    wp = random_walk(10_000, 10_000)
    with sigint_after(0.5) as sig, pytest.raises(KeyboardInterrupt):
        tofly.plan(wp, accel_max=20.0)
    latency = sig.latency()
    assert latency < LATENCY, f"KeyboardInterrupt {latency:.2f} s after SIGINT"
    # The optimiser is usable again at once, and its next answer is a normal one.
    assert tofly.plan(random_walk(12, 1), accel_max=20.0).optimizer.converged


def test_ctrl_c_is_not_held_up_by_another_threads_plan():
    # Another Python thread plans 10,000 waypoints (~8 s here) from 0.2 s on; SIGINT comes at 0.5 s.
    # When the runs were rayon jobs, the main thread's could be buried under the other's on a rayon
    # worker (taken while it waited in a join) and end only with it: KeyboardInterrupt 5-12 s late.
    other_done: list[float] = []

    def other() -> None:
        time.sleep(0.2)
        tofly.plan(random_walk(10_000, 2), accel_max=20.0)
        other_done.append(time.perf_counter())

    thread = threading.Thread(target=other)
    thread.start()
    try:
        with sigint_after(0.5) as sig, pytest.raises(KeyboardInterrupt):
            tofly.plan(random_walk(10_000, 10_000), accel_max=20.0)
        latency = sig.latency()
    finally:
        thread.join()
    assert latency < LATENCY, f"KeyboardInterrupt {latency:.2f} s after SIGINT"
    assert other_done, "the other thread's plan did not finish"


def test_plan_nlp_stops_on_ctrl_c_and_restores_the_handler():
    # 1,000 waypoints at K = 1 (1,998 pieces, at the NLP's bound): ~1 s of CasADi build, then ~140
    # IPOPT iterations of ~0.07 s. The signal comes 0.3 s into IPOPT's iterations, which the first
    # progress call marks, so that it tests the stop through IPOPT's callback, not the build.
    wp = random_walk(1_000, 1_000)
    sig = SigintTimer(0.3)
    try:
        with pytest.raises(KeyboardInterrupt):
            tofly.plan(wp, accel_max=20.0, method="nlp", progress=lambda *_: sig.start())
        latency = sig.latency()
        assert latency < LATENCY, f"KeyboardInterrupt {latency:.2f} s after SIGINT"
    finally:
        sig.stop()
    # The handler held during IPOPT's run is Python's own again.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_sigint_handler_that_returns_lets_the_nlp_finish():
    # A handler that does not raise does not ask for an interruption: the IPOPT run it stopped is run
    # again, and the result is the same as without the signal.
    wp = random_walk(20, 3)
    calls: list[int] = []
    sent: list[bool] = []

    def count(signum: int, frame: object) -> None:
        calls.append(signum)

    def progress(iteration: int, objective: float, inf_pr: float) -> None:
        if not sent:
            sent.append(True)
            signal.raise_signal(signal.SIGINT)

    previous = signal.signal(signal.SIGINT, count)
    try:
        res = solve_waypoint_nlp(wp, accel_max=20.0, progress=progress)
        assert signal.getsignal(signal.SIGINT) is count
    finally:
        signal.signal(signal.SIGINT, previous)
    assert calls == [signal.SIGINT]
    assert res.success
    plain = solve_waypoint_nlp(wp, accel_max=20.0, settings=NlpSettings())
    # The same deterministic IPOPT run from the same start: equal to rounding (1e-9 relative).
    assert res.total_time == pytest.approx(plain.total_time, rel=1e-9)


#: A plan of at most 128 waypoints (``tofly._core`` works those on the calling thread, where it runs
#: Python's signal handlers itself, every 10 ms) that takes long: a drone 0.4 % above hover on a random
#: walk, whose Newton run does not converge (10,000 iterations, the most, take ~3.5 s here).
SMALL_AND_SLOW = dict(waypoints=random_walk(128, 2), accel_max=9.85)

#: Largest time from SIGINT to the handler's run (or KeyboardInterrupt) in a plan worked on the calling
#: thread, s: the handlers run every 10 ms of it and the core stops within a segment solve; 0.5 s
#: leaves room for a loaded machine, and is far below the seconds the plans here run on unstopped.
SMALL_LATENCY = 0.5


def test_a_small_plan_stops_on_ctrl_c_on_the_calling_thread():
    # SIGINT at 0.3 s into ~3.5 s of Newton iterations.
    with sigint_after(0.3) as sig, pytest.raises(KeyboardInterrupt):
        tofly.plan(**SMALL_AND_SLOW, max_iterations=tofly.defaults.MAX_NEWTON_ITERATIONS)
    latency = sig.latency()
    assert latency < SMALL_LATENCY, f"KeyboardInterrupt {latency:.2f} s after SIGINT"


def test_a_handler_that_returns_lets_a_small_plan_finish():
    # The handler runs while the plan is worked (the optimiser runs the handlers itself), does not
    # raise, and the plan goes on to the answer it gives without the signal (deterministic: equal).
    from tofly import _core

    wp, amax = SMALL_AND_SLOW["waypoints"], SMALL_AND_SLOW["accel_max"]
    args = (wp, np.zeros(3), np.zeros(3))
    kw = dict(
        accel_max=amax,
        gravity=np.array([0.0, 0.0, -9.80665]),
        speed_caps=np.full(len(wp), np.inf),
        max_iterations=tofly.defaults.MAX_NEWTON_ITERATIONS,
    )
    calls: list[float] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: calls.append(time.perf_counter()))
    try:
        with sigint_after(0.05) as sig:
            plan = _core.optimize_velocities(*args, **kw)
            ended = time.perf_counter()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert sig.fired_at is not None and ended - sig.fired_at > 2 * SMALL_LATENCY, "too quick to tell"
    assert len(calls) == 1, calls
    late = calls[0] - sig.fired_at
    assert late < SMALL_LATENCY, f"the handler ran {late:.2f} s after SIGINT"
    plain = _core.optimize_velocities(*args, **kw)
    assert (plan.stop, plan.iterations) == (plain.stop, plain.iterations)
    assert np.array_equal(plan.durations, plain.durations)


def test_ctrl_c_does_not_stop_a_small_plan_on_another_thread():
    # Signals are the main thread's: a small plan worked on another thread, still running when SIGINT
    # comes, goes on to its answer while the main thread takes the KeyboardInterrupt.
    done: list[tuple[object, float]] = []

    def other() -> None:
        plan = tofly.plan(**SMALL_AND_SLOW, max_iterations=tofly.defaults.MAX_NEWTON_ITERATIONS)
        done.append((plan, time.perf_counter()))

    thread = threading.Thread(target=other)
    thread.start()
    try:
        with sigint_after(0.2) as sig, pytest.raises(KeyboardInterrupt):
            time.sleep(0.2 + 2 * LATENCY)
    finally:
        thread.join()
    assert done, "the other thread's plan did not end in a plan"
    plan, ended = done[0]
    assert isinstance(plan, tofly.Trajectory)
    assert sig.fired_at is not None and ended > sig.fired_at + SMALL_LATENCY, "the plan ended before SIGINT"
