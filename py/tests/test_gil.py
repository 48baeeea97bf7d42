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


def thread_cpu_ticks() -> dict:
    """CPU time (clock ticks) of every thread of this process, by thread id (Linux)."""
    out = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue  # the thread ended
        out[tid] = int(fields[11]) + int(fields[12])  # utime + stime
    return out


def concurrent_windows(n_builds: int = 2, window: float = 0.25) -> tuple:
    """Runs `n_builds` builds (one worker thread each) in Python threads while sampling the
    CPU time of every thread: returns (windows in which two or more build threads gained
    CPU time, windows sampled). Serialised by the GIL, one build would not start before the
    other ended, so no window but the hand-over could see two of them work."""
    before = set(thread_cpu_ticks())
    threads = [threading.Thread(target=timed_build) for _ in range(n_builds)]
    for th in threads:
        th.start()
    last = thread_cpu_ticks()
    both, windows = 0, 0
    deadline = time.perf_counter() + 300
    while any(th.is_alive() for th in threads) and time.perf_counter() < deadline:
        time.sleep(window)
        now = thread_cpu_ticks()
        busy = [t for t, v in now.items() if t not in before and v > last.get(t, 0)]
        # The Python threads that called build() only wait; the pools' workers compute.
        windows += 1
        both += len(busy) >= 2
        last = now
    for th in threads:
        th.join()
    return both, windows


def two_at_once(run) -> float:
    threads = [threading.Thread(target=run) for _ in range(2)]
    t = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    return time.perf_counter() - t


def test_two_builds_compute_at_the_same_time():
    """Whatever the machine's load: while two builds run in two Python threads, both builds'
    worker threads gain CPU time in most sampling windows."""
    both, windows = concurrent_windows()
    assert windows >= 3, "the builds are too short to tell"
    assert both >= 0.5 * windows, (both, windows)


def test_two_threads_build_in_about_the_time_of_one():
    """Two builds (one worker thread each) in two Python threads take about the time of one:
    the ratio two-at-once / (2 × one) is about 0.5 on two free cores, 1 if the GIL serialised
    them. The machine may be busy with other work (then nothing can run faster in parallel),
    so each round also measures what it can do in parallel right now, with two processes of
    the command line (no GIL involved): in a round where the processes show two free cores,
    the threads must show them too. When no round does, the threads must at least compute at
    the same time (as in the test above)."""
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
    for _ in range(4):
        proc = two_at_once(process) / (2 * timed(process))
        py = two_at_once(timed_build) / (2 * timed(timed_build))
        rounds.append((round(py, 3), round(proc, 3)))
        if proc < 0.8 and py < 0.8:
            return
    free = [r for r in rounds if r[1] < 0.75]
    if free:
        assert min(py for py, proc in free) < 0.8, f"(python, processes) ratios: {rounds}"
    else:
        both, windows = concurrent_windows()
        assert both >= 0.5 * windows and windows >= 3, (rounds, both, windows)
