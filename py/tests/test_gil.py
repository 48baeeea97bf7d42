"""Long calls release the GIL: Python code runs while a build runs, and two threads building
at once take about the time of one on two cores."""

from __future__ import annotations

import os
import subprocess
import threading
import time

import whorl
from conftest import whorl_bin

MODEL = "helix-1000"
RES = 160


def timed_build(threads: int = 1) -> float:
    t = time.perf_counter()
    whorl.build(MODEL, res=RES, threads=threads)
    return time.perf_counter() - t


def test_python_code_runs_while_a_build_runs():
    done = threading.Event()
    ticks = 0

    def work():
        whorl.build(MODEL, res=RES, threads=1)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    start = time.perf_counter()
    while not done.is_set() and time.perf_counter() - start < 300:
        ticks += 1
        time.sleep(0.001)
    elapsed = time.perf_counter() - start
    t.join()
    assert done.is_set()
    # With the GIL held for the build this loop could not run at all until it ended; released,
    # it ticks about once a millisecond throughout.
    assert elapsed > 0.2, "the build is too short to tell"
    assert ticks > 0.2 * elapsed / 0.001, (ticks, elapsed)


def two_at_once(run) -> float:
    threads = [threading.Thread(target=run) for _ in range(2)]
    t = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    return time.perf_counter() - t


def test_two_threads_build_in_about_the_time_of_one():
    """Two builds (one worker thread each) in two Python threads take about the time of one:
    the ratio two-at-once / (2 × one) is about 0.5 on two free cores, 1 if the GIL serialised
    them. The machine may be busy with other work, so each round also measures what it can
    do in parallel right now, with two processes of the command line (no GIL involved), and
    the threads must do as well as the processes in a round where the processes show two
    free cores."""
    assert (os.cpu_count() or 1) >= 2, "needs two cores"
    cmd = [str(whorl_bin()), "build", MODEL, "--res", str(RES), "--threads", "1"]

    def process():
        subprocess.run(cmd, check=True, capture_output=True, timeout=300)

    def timed(run) -> float:
        t = time.perf_counter()
        run()
        return time.perf_counter() - t

    timed_build()  # warm up
    rounds = []
    for _ in range(6):
        py = two_at_once(timed_build) / (2 * timed(timed_build))
        proc = two_at_once(process) / (2 * timed(process))
        rounds.append((round(py, 3), round(proc, 3)))
        if proc < 0.8 and py < 0.8:
            return
    free = [r for r in rounds if r[1] < 0.8]
    assert free, f"the machine never had two free cores to show it (python, processes): {rounds}"
    assert min(py for py, proc in free) < 0.8, f"(python, processes) ratios: {rounds}"
