"""The Dask driver (``whorl.dask``): a local cluster of 2 worker processes (with either engine:
in-process through ``whorl.TilePlan``, or the ``whorl`` binary as a subprocess), a task that
kills its own worker on its first attempt, retries disabled, and a ``dask scheduler`` +
``dask worker`` pair started as subprocesses all give the bytes of the untiled ``whorl
build``, or fail cleanly with no output. Every scheduler and worker binds 127.0.0.1 with no
dashboard; every wait is bounded."""

from __future__ import annotations

import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import pytest

# Dask is what these tests are about: a missing `distributed` fails them, never skips them.
import cloudpickle  # noqa: E402
import distributed  # noqa: E402,F401

import whorl.dask as wd  # noqa: E402

# The tasks below run on the workers: ship them by value (the test module is not importable
# there).
cloudpickle.register_pickle_by_value(sys.modules[__name__])

MODEL = ["helix-100", "--res", "256", "--tile-blocks", "1", "--tiles-per-task", "3"]


def whorl_bin() -> str:
    p = os.environ.get("WHORL_BIN") or str(pathlib.Path(__file__).resolve().parents[2] / "target" / "release" / "whorl")
    if not os.path.isfile(p):
        pytest.fail(f"the whorl binary {p} is missing: set WHORL_BIN")
    os.environ["WHORL_BIN"] = p
    return p


@pytest.fixture(scope="module")
def untiled(tmp_path_factory) -> bytes:
    """The untiled build's bytes (one sampling, one narrow band, one write)."""
    d = tmp_path_factory.mktemp("untiled")
    out = d / "untiled.vdb"
    r = subprocess.run(
        [whorl_bin(), "build", "helix-100", "--res", "256", "--max-memory", "1T", "-o", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert r.returncode == 0, r.stderr
    return out.read_bytes()


def drive(args, **kw) -> int:
    whorl_bin()
    return wd.run([*args, "--timeout", "300"], **kw)


@pytest.mark.parametrize("engine", ["inprocess", "subprocess"])
def test_local_cluster_of_two_workers_gives_the_untiled_bytes_and_resumes(tmp_path, untiled, capsys, engine):
    out = tmp_path / "out.vdb"
    work = tmp_path / "work"
    # In-process is the default when the extension imports (it does: this test imports it).
    chosen = ["--engine", engine] if engine == "subprocess" else []
    assert drive([*MODEL, "-o", str(out), "--workers", "2", "--work-dir", str(work), "--keep-parts", *chosen]) == 0
    err = capsys.readouterr().err
    assert f"engine {engine}" in err, err
    assert out.read_bytes() == untiled
    parts = sorted((work / "parts").glob("part-*.wpart"))
    assert len(parts) == 5, parts
    if engine == "subprocess":
        return  # the resume below is the driver's, the same for both engines
    # A crash lost one part and left a dead attempt's temporary (of another host): the
    # rerun removes the temporary, rebuilds only the lost part, and gives the same bytes.
    parts[2].unlink()
    stale = work / "parts" / ".part-000006-000009.wpart.tmp.elsewhere.4242"
    stale.write_bytes(b"WHORLPRT")
    out.unlink()
    assert drive([*MODEL, "-o", str(out), "--workers", "2", "--work-dir", str(work)]) == 0
    err = capsys.readouterr().err
    assert "4 of 5 parts already built and valid: skipped" in err, err
    assert "removed 1 temporaries" in err, err
    assert "part 5/5" in err, err
    assert out.read_bytes() == untiled
    assert not work.exists(), "the plan and the parts are cleaned up"


def _kills_its_worker_first(marks: str):
    """A task that, on the first attempt of the range starting at tile 3, kills its own
    worker process (SIGKILL), and otherwise builds the part."""

    def task(whorl, plan, a, b, parts_dir, threads=None):
        mark = os.path.join(marks, f"attempt-{a}")
        if a == 3 and not os.path.exists(mark):
            open(mark, "w").close()
            os.kill(os.getpid(), signal.SIGKILL)
        return wd.build_part_task(whorl, plan, a, b, parts_dir, threads)

    return task


def test_a_task_killing_its_worker_is_retried_to_the_same_bytes(tmp_path, untiled):
    out = tmp_path / "out.vdb"
    marks = tmp_path / "marks"
    marks.mkdir()
    task = _kills_its_worker_first(str(marks))
    assert drive([*MODEL, "-o", str(out), "--workers", "2", "--retries", "2"], task=task) == 0
    assert (marks / "attempt-3").exists(), "the worker was killed once"
    assert out.read_bytes() == untiled


def test_with_retries_disabled_the_driver_fails_cleanly(tmp_path, capsys):
    out = tmp_path / "out.vdb"
    marks = tmp_path / "marks"
    marks.mkdir()
    task = _kills_its_worker_first(str(marks))
    assert drive([*MODEL, "-o", str(out), "--workers", "2", "--retries", "0"], task=task) == 1
    err = capsys.readouterr().err
    # The killed worker's task fails (and any queued on that worker with it).
    assert re.search(r"tiles \d+\.\.\d+ failed after 0 retries \(KilledWorker", err), err
    assert "no out.vdb was written" in err, err
    assert not out.exists()
    leftovers = [p.name for p in tmp_path.rglob("*") if p.name.startswith("out.vdb") and p.is_file()]
    assert leftovers == [], leftovers


def _workers(sched_file: pathlib.Path) -> dict:
    """The workers the scheduler knows (a short-lived client, bounded by its timeout)."""
    from distributed import Client

    with Client(scheduler_file=str(sched_file), timeout=30) as c:
        return c.scheduler_info(n_workers=-1).get("workers", {})


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=20)


def test_scheduler_and_worker_subprocesses_give_the_untiled_bytes(tmp_path, untiled, capsys):
    whorl_bin()
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    log = open(tmp_path / "dask.log", "w")
    # --no-dashboard alone still leaves each process's HTTP server (health, metrics) on all
    # interfaces: --dashboard-address puts it on 127.0.0.1 too.
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
         "--no-dashboard", "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(sched_file)],
        stdout=log, stderr=subprocess.STDOUT, env=env,
    )
    worker = None
    try:
        t0 = time.monotonic()
        while not sched_file.exists() or sched_file.stat().st_size == 0:
            assert time.monotonic() - t0 < 60, "the scheduler did not start"
            assert scheduler.poll() is None, (tmp_path / "dask.log").read_text()
            time.sleep(0.1)
        worker = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file", str(sched_file),
             "--host", "127.0.0.1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
             "--nworkers", "2", "--nthreads", "1",
             "--memory-limit", "0"],
            stdout=log, stderr=subprocess.STDOUT, env=env,
        )
        out = tmp_path / "out.vdb"
        t0 = time.monotonic()
        while len(_workers(sched_file)) < 2:
            assert time.monotonic() - t0 < 60, "the workers did not join"
            assert worker.poll() is None, (tmp_path / "dask.log").read_text()
            time.sleep(0.2)
        # In-process, with no --threads: each task takes this machine's cores divided by the
        # two workers' single task slots.
        assert drive([*MODEL, "-o", str(out), "--scheduler-file", str(sched_file)]) == 0
        err = capsys.readouterr().err
        assert "engine inprocess" in err, err
        want = max(len(os.sched_getaffinity(0)) // 2, 1)
        lines = [line for line in err.splitlines() if "whorl.dask: part " in line]
        assert len(lines) == 5 and all(f"({want} threads)" in line for line in lines), err
        assert out.read_bytes() == untiled
    finally:
        if worker is not None:
            _stop(worker)
        _stop(scheduler)
        log.close()
