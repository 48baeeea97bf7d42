"""Distributed builds on Dask: ``python -m whorl.dask MODEL --res N -o OUT.vdb``.

The driver plans the build (``whorl plan``), submits ranges of tiles to a Dask cluster (each
task runs ``whorl build --plan --tiles A..B --part-out DIR`` on a worker), skips the parts a
previous run already left valid, shows one progress line per part, and assembles the parts
(``whorl assemble``) into OUT.vdb: byte for byte the untiled build. Parts travel through a
shared filesystem (the work folder), never as task results; a task returns only a few
numbers about its part.

Clusters: ``--workers K`` starts a local cluster of K worker processes (scheduler and workers
on 127.0.0.1, no dashboard); ``--scheduler ADDRESS`` or ``--scheduler-file F`` joins an
existing one, whose workers must see the work folder, the model's files and the ``whorl``
binary at the same paths.

Failures: a task whose worker dies is run again elsewhere by Dask (a rebuilt part has the
same bytes); past ``--retries`` the driver cancels the rest, says which tiles failed and
why, exits non-zero and writes no OUT. Temporaries of dead attempts are removed by the
driver only, before it submits anything and after it assembled (a task never removes
another's temporary: a process id says nothing about another host).

The driver runs the ``whorl`` binary as a subprocess: ``$WHORL_BIN``, else ``whorl`` on the
PATH. See docs/distributed.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

PART_MAGIC = b"WHORLPRT"
PART_END = b"WHORLEND"
PART_VERSION = 1
PART_HEADER_LEN = 64
PART_TRAILER_LEN = 16

#: Seconds a ``whorl plan`` or ``whorl assemble`` may take before the driver gives up.
STEP_TIMEOUT = 24 * 3600.0


class DriverError(RuntimeError):
    """A distributed build that cannot go on (the message says why)."""


def whorl_binary() -> str:
    """The ``whorl`` command line: ``$WHORL_BIN``, else ``whorl`` on the PATH."""
    env = os.environ.get("WHORL_BIN")
    if env:
        if not os.path.isfile(env) or not os.access(env, os.X_OK):
            raise DriverError(f"WHORL_BIN={env} is not an executable file")
        return os.path.abspath(env)
    found = shutil.which("whorl")
    if not found:
        raise DriverError("no whorl binary: set WHORL_BIN or put whorl on the PATH")
    return os.path.abspath(found)


def part_name(a: int, b: int) -> str:
    """The file name of the part of tiles a..b (b excluded), as ``whorl build`` writes it."""
    return f"part-{a:06d}-{b:06d}.wpart"


def is_part_temporary(name: str) -> bool:
    """Whether ``name`` is a part's temporary (``.part-….wpart.tmp.HOST.PID``)."""
    return name.startswith(".part-") and ".wpart.tmp." in name


def part_is_valid(path: Path, plan_hash: str, a: int, b: int) -> bool:
    """Whether ``path`` is a finished part of tiles a..b of the plan with hash ``plan_hash``:
    the header, the size and the CRC-32 of the part format (docs/distributed.md)."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(PART_HEADER_LEN)
            if len(head) < PART_HEADER_LEN or head[:8] != PART_MAGIC:
                return False
            version, header_len = int.from_bytes(head[8:12], "little"), int.from_bytes(head[12:16], "little")
            first, end = int.from_bytes(head[32:36], "little"), int.from_bytes(head[36:40], "little")
            payload = int.from_bytes(head[48:56], "little")
            if (
                version != PART_VERSION
                or header_len != PART_HEADER_LEN
                or head[16:32] != bytes.fromhex(plan_hash)
                or (first, end) != (a, b)
                or payload == 0
                or size != PART_HEADER_LEN + payload + PART_TRAILER_LEN
            ):
                return False
            crc = zlib.crc32(head)
            left = payload
            while left > 0:
                chunk = f.read(min(left, 1 << 20))
                if not chunk:
                    return False
                crc = zlib.crc32(chunk, crc)
                left -= len(chunk)
            trailer = f.read(PART_TRAILER_LEN)
        return (
            len(trailer) == PART_TRAILER_LEN
            and trailer[8:16] == PART_END
            and int.from_bytes(trailer[0:4], "little") == crc
        )
    except (OSError, ValueError):
        return False


def remove_temporaries(parts_dir: Path) -> int:
    """Removes every part temporary (and task report) in ``parts_dir``; the driver calls it
    only while no task of its own runs. Returns how many."""
    n = 0
    if parts_dir.is_dir():
        for e in parts_dir.iterdir():
            if is_part_temporary(e.name) or e.name.startswith(".report-"):
                try:
                    e.unlink()
                    n += 1
                except FileNotFoundError:
                    pass
    return n


def _die_with_parent() -> None:
    """In the child: get SIGKILL when the thread that started it (the worker's) dies, so a
    killed worker leaves no build running behind it (Linux; elsewhere nothing)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001 - best effort on systems without prctl
        pass


def build_part_task(
    whorl: str, plan: str, a: int, b: int, parts_dir: str, threads: Optional[int] = None
) -> Dict[str, object]:
    """The task: ``whorl build --plan PLAN --tiles a..b --part-out DIR`` on the worker. The part
    stays on the filesystem; the result is its path and a few numbers (the part's report)."""
    report = os.path.join(parts_dir, f".report-{a:06d}-{b:06d}-{os.getpid()}.json")
    cmd = [whorl, "build", "--plan", plan, "--tiles", f"{a}..{b}", "--part-out", parts_dir, "--report", report]
    if threads:
        cmd += ["--threads", str(threads)]
    t0 = time.monotonic()
    r = subprocess.run(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        timeout=STEP_TIMEOUT,
        preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
    )
    if r.returncode != 0:
        tail = "\n".join(r.stderr.strip().splitlines()[-5:])
        raise RuntimeError(f"whorl build --tiles {a}..{b} exited with {r.returncode}: {tail}")
    try:
        with open(report) as f:
            rep = json.load(f)
    finally:
        try:
            os.unlink(report)
        except FileNotFoundError:
            pass
    return {
        "tiles": [a, b],
        "bytes": rep.get("bytes"),
        "seconds": time.monotonic() - t0,
        "seconds_plan": rep.get("seconds_plan"),
        "peak_rss_bytes": rep.get("peak_rss_bytes"),
        "host": os.uname().nodename,
    }


def _run_step(cmd: List[str], what: str) -> None:
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=STEP_TIMEOUT)
    if r.returncode != 0:
        raise DriverError(f"{what} failed ({r.returncode}): {r.stderr.strip()}")


def ranges(n: int, per_task: int) -> List[Tuple[int, int]]:
    """Tiles 0..n cut into consecutive ranges of ``per_task`` tiles."""
    return [(a, min(a + per_task, n)) for a in range(0, n, per_task)]


def parser() -> argparse.ArgumentParser:
    """The command line of ``python -m whorl.dask``."""
    p = argparse.ArgumentParser(
        prog="python -m whorl.dask",
        description="Build a Whorl model on a Dask cluster: plan, build ranges of tiles on the workers, "
        "assemble OUT.vdb (the untiled build's bytes).",
    )
    p.add_argument("model", help="a built-in model name or a .ron scene (a path every worker sees)")
    res = p.add_mutually_exclusive_group()
    res.add_argument("--res", type=int, help="voxels along the longest side (default 256)")
    res.add_argument("--voxel-size", type=float, help="the voxel size in world units")
    p.add_argument("--band", type=float, help="half width of the narrow band in voxels")
    p.add_argument("--seed", type=int, help="the model's seed")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE", help="a model parameter")
    p.add_argument("--params", metavar="FILE.ron", help="a RON file of model parameters")
    p.add_argument("--fog", action="store_true", help="also write the density fog volume")
    p.add_argument("--half", action="store_true", help="store float and vec3 values as halves")
    tiles = p.add_mutually_exclusive_group()
    tiles.add_argument("--tile-blocks", type=int, metavar="K", help="128³ blocks per tile")
    tiles.add_argument("--max-memory", metavar="SIZE", help="peak memory per tile to aim for (e.g. 2G)")
    p.add_argument("--tiles-per-task", type=int, default=1, metavar="T", help="tiles per task (default 1)")
    p.add_argument("-o", "--output", required=True, help="the .vdb file to write")
    p.add_argument("--work-dir", help="the shared folder of the plan and the parts (default OUT.parts)")
    p.add_argument("--keep-parts", action="store_true", help="keep the plan and the parts after assembling")
    p.add_argument("--report", help="the assemble report (JSON) to write")
    cl = p.add_mutually_exclusive_group()
    cl.add_argument("--workers", type=int, help="start a local cluster of K worker processes (default 2)")
    cl.add_argument("--scheduler", metavar="ADDRESS", help="the address of a running Dask scheduler")
    cl.add_argument("--scheduler-file", metavar="F", help="the scheduler file of a running Dask scheduler")
    p.add_argument("--threads", type=int, help="threads of each whorl build (default: cores / workers on a local cluster)")
    p.add_argument("--retries", type=int, default=2, help="times a failed task is run again (default 2; 0: none)")
    p.add_argument("--timeout", type=float, default=STEP_TIMEOUT, help="seconds the tasks may take in all")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def _plan_cmd(whorl: str, a: argparse.Namespace, plan: Path, tile_blocks: Optional[int]) -> List[str]:
    cmd = [whorl, "plan", a.model, "-o", str(plan)]
    if a.res is not None:
        cmd += ["--res", str(a.res)]
    if a.voxel_size is not None:
        cmd += ["--voxel-size", repr(a.voxel_size)]
    if a.band is not None:
        cmd += ["--band", repr(a.band)]
    if a.seed is not None:
        cmd += ["--seed", str(a.seed)]
    for kv in a.param:
        cmd += ["--param", kv]
    if a.params:
        cmd += ["--params", a.params]
    if a.fog:
        cmd.append("--fog")
    if a.half:
        cmd.append("--half")
    if tile_blocks is not None:
        cmd += ["--tile-blocks", str(tile_blocks)]
    elif a.max_memory:
        cmd += ["--max-memory", a.max_memory]
    return cmd


def _client(a: argparse.Namespace):
    """The Dask client (and the local cluster it owns, if any)."""
    import dask
    from distributed import Client, LocalCluster

    if a.scheduler:
        return Client(a.scheduler, timeout=60), None
    if a.scheduler_file:
        return Client(scheduler_file=a.scheduler_file, timeout=60), None
    k = a.workers if a.workers is not None else 2
    if k < 1:
        raise DriverError(f"--workers must be at least 1, got {k}")
    # A killed worker counts as a failure of its task: allow as many as --retries.
    dask.config.set({"distributed.scheduler.allowed-failures": max(a.retries, 0)})
    cluster = LocalCluster(
        n_workers=k,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        memory_limit=0,
    )
    return Client(cluster, timeout=60), cluster


def run(
    argv: Optional[Sequence[str]] = None,
    *,
    task: Callable[..., Dict[str, object]] = build_part_task,
    out=None,
) -> int:
    """Runs the driver with the command line ``argv``; returns the exit status. ``task`` is
    the function the workers run for a range of tiles (``build_part_task``'s signature);
    progress lines go to ``out`` (default: standard error)."""
    a = parser().parse_args(argv)

    def say(*m) -> None:
        if not a.quiet:
            print("whorl.dask:", *m, file=out or sys.stderr, flush=True)

    try:
        return _drive(a, task, say)
    except DriverError as e:
        print(f"whorl.dask: {e}", file=sys.stderr, flush=True)
        return 1


def _drive(a: argparse.Namespace, task, say) -> int:
    if a.tiles_per_task < 1:
        raise DriverError(f"--tiles-per-task must be at least 1, got {a.tiles_per_task}")
    if a.retries < 0:
        raise DriverError(f"--retries must be at least 0, got {a.retries}")
    whorl = whorl_binary()
    output = Path(a.output).absolute()
    if output.is_dir():
        raise DriverError(f"-o {output} is a folder")
    work = Path(a.work_dir).absolute() if a.work_dir else output.with_name(output.name + ".parts")
    parts_dir = work / "parts"
    parts_dir.mkdir(parents=True, exist_ok=True)
    plan = work / "plan.json"
    t0 = time.monotonic()

    from distributed import as_completed

    client, cluster = _client(a)
    try:
        nworkers = max(len(client.scheduler_info(n_workers=-1).get("workers", {})), 1)
        threads = a.threads
        if threads is None and cluster is not None:
            threads = max((os.cpu_count() or 1) // nworkers, 1)

        _run_step(_plan_cmd(whorl, a, plan, a.tile_blocks), "whorl plan")
        p = json.loads(plan.read_text())
        # Without a tile size, the memory rule may give fewer tiles than the cluster can
        # build at once: plan again with smaller tiles (the bytes are the same).
        want = 4 * nworkers
        if a.tile_blocks is None and len(p["tiles"]) < want and p["tile_blocks"] > 1:
            k = max(1, math.ceil(p["cell_count"] / want))
            if k < p["tile_blocks"]:
                _run_step(_plan_cmd(whorl, a, plan, k), "whorl plan")
                p = json.loads(plan.read_text())
        n = len(p["tiles"])
        say(f"{p['name']}: {p['cell_count']} blocks in {n} tiles of up to {p['tile_blocks']}, "
            f"{nworkers} workers, plan {time.monotonic() - t0:.1f} s")

        stale = remove_temporaries(parts_dir)
        if stale:
            say(f"removed {stale} temporaries of earlier attempts")
        todo, done = [], []
        for r in ranges(n, a.tiles_per_task):
            path = parts_dir / part_name(*r)
            (done if part_is_valid(path, p["hash"], *r) else todo).append(r)
        if done:
            say(f"{len(done)} of {len(done) + len(todo)} parts already built and valid: skipped")

        futures = {}
        for r in todo:
            f = client.submit(
                task, whorl, str(plan), r[0], r[1], str(parts_dir), threads,
                key=f"whorl-part-{p['hash'][:12]}-{r[0]}-{r[1]}",
                pure=False,
                retries=a.retries,
            )
            futures[f] = r
        finished = len(done)
        total = len(done) + len(todo)
        try:
            for f in as_completed(list(futures), timeout=a.timeout):
                r = futures[f]
                if f.status != "finished":
                    err = f.exception()
                    for g in futures:
                        g.cancel()
                    raise DriverError(
                        f"tiles {r[0]}..{r[1]} failed after {a.retries} retries "
                        f"({type(err).__name__}: {err}); no {output.name} was written"
                    )
                info = f.result()
                finished += 1
                peak = info.get("peak_rss_bytes")
                peak = f", peak {peak / 2**20:.0f} MiB" if isinstance(peak, (int, float)) else ""
                say(f"part {finished}/{total}: tiles {r[0]}..{r[1]} on {info.get('host')}, "
                    f"{info.get('bytes')} bytes, {info.get('seconds', 0):.1f} s{peak}")
        except TimeoutError:
            for g in futures:
                g.cancel()
            raise DriverError(f"the tasks took over --timeout {a.timeout} s; no {output.name} was written")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

    all_parts = [str(parts_dir / part_name(*r)) for r in ranges(n, a.tiles_per_task)]
    for r in ranges(n, a.tiles_per_task):
        if not part_is_valid(parts_dir / part_name(*r), p["hash"], *r):
            raise DriverError(f"the part of tiles {r[0]}..{r[1]} is missing or damaged after its task")
    ta = time.monotonic()
    cmd = [whorl, "assemble", str(plan), *all_parts, "-o", str(output)]
    if a.report:
        cmd += ["--report", a.report]
    _run_step(cmd, "whorl assemble")
    say(f"assembled {output} from {len(all_parts)} parts in {time.monotonic() - ta:.1f} s; "
        f"{time.monotonic() - t0:.1f} s in all")
    remove_temporaries(parts_dir)
    if not a.keep_parts:
        for q in parts_dir.iterdir():
            if q.name.startswith("part-") and q.name.endswith(".wpart"):
                q.unlink()
        plan.unlink()
        for d in (parts_dir, work):
            try:
                d.rmdir()
            except OSError:
                pass
    return 0


def main() -> None:
    """``python -m whorl.dask``."""
    sys.exit(run())


if __name__ == "__main__":
    main()
