"""Batch calls release the GIL: a Python thread keeps running meanwhile."""

from __future__ import annotations

import threading
import time
from typing import Callable

import numpy as np

import perimo


def ticks_during(call: Callable[[], object]) -> tuple[int, float]:
    """Runs `call` while a Python thread counts; returns (ticks during the
    call, seconds the call took)."""
    stop = threading.Event()
    ticks = [0]
    started = threading.Event()

    def count() -> None:
        started.set()
        while not stop.is_set():
            ticks[0] += 1

    t = threading.Thread(target=count)
    t.start()
    started.wait()
    time.sleep(0.01)
    before = ticks[0]
    t0 = time.perf_counter()
    call()
    elapsed = time.perf_counter() - t0
    during = ticks[0] - before
    stop.set()
    t.join()
    return during, elapsed


def rate_without_call() -> float:
    """Ticks per second of the counting thread when nothing else runs."""
    during, elapsed = ticks_during(lambda: time.sleep(0.1))
    return during / elapsed


def assert_released(call: Callable[[], object]) -> None:
    rate = rate_without_call()
    during, elapsed = ticks_during(call)
    assert elapsed > 0.05, f"the call took only {elapsed:.3f} s: make it longer"
    # With the GIL held for the whole call the counter would stand still
    # (the thread could run only in the 5 ms switch intervals before the
    # call starts). Released, it counts at a good part of its free rate
    # (2 cores, but shared with other work: ask for 10 %).
    assert during > 0.1 * rate * elapsed, (during, rate, elapsed)


def test_world_run_releases_the_gil() -> None:
    world = perimo.World()
    s = world.state
    assert_released(lambda: world.run_impedance(6000, s.tool_position, s.tool_orientation))


def test_dmp_rollout_releases_the_gil() -> None:
    dmp = perimo.PeriodicDmp(6, 50, 6.0)
    assert_released(lambda: dmp.rollout(0.0005, 400_000))


def test_oscillator_run_releases_the_gil() -> None:
    osc = perimo.AdaptiveOscillator(max_substep=2e-5)
    y = np.sin(np.arange(0.0, 60.0, 0.002) * 5.0)
    assert_released(lambda: osc.run(y, 0.002))


def test_two_worlds_run_in_parallel_threads() -> None:
    """Two batch calls on different objects from two threads both finish,
    with results identical to running them one after the other."""
    worlds = [perimo.World("armar3"), perimo.World("armar3")]
    q = worlds[0].home_configuration + 0.02
    results: list[dict[str, np.ndarray]] = [{}, {}]

    def work(i: int) -> None:
        results[i] = worlds[i].run_joint_position(500, q)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    reference = perimo.World("armar3").run_joint_position(500, q)
    for r in results:
        assert np.array_equal(r["q"], reference["q"])


def test_an_object_busy_in_a_batch_call_refuses_other_threads_cleanly() -> None:
    """While a batch call works on an object (GIL released), another thread
    touching that same object gets pyo3's RuntimeError ("already mutably
    borrowed") at once: no data race, no deadlock, no crash. Other objects
    stay usable."""
    world = perimo.World()
    s = world.state
    done = threading.Event()

    def work() -> None:
        world.run_impedance(4000, s.tool_position, s.tool_orientation)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    refused = 0
    other = perimo.PeriodicDmp(1, 5, 6.0)
    while not done.is_set():
        try:
            _ = world.time
        except RuntimeError as e:
            assert "borrow" in str(e)
            refused += 1
        other.step(0.002)
        time.sleep(0.001)
    t.join()
    assert refused > 0
    assert world.time > 7.9  # the batch finished: 4000 steps at 500 Hz
