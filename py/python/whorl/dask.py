"""Distributed builds on Dask: ``python -m whorl.dask MODEL --res N -o OUT.vdb``.

The driver plans the build (``whorl plan``), submits ranges of tiles to a Dask cluster (each
task builds the part of tiles A..B on a worker, as ``whorl build --plan --tiles A..B
--part-out DIR`` does), skips the parts a previous run already left valid, shows one
progress line per part, and assembles the parts (``whorl assemble``) into OUT.vdb: byte for byte the untiled build. Parts travel through a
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

Engines (``--engine``): ``inprocess`` (the default when the extension ``whorl._whorl``
imports) plans and assembles in the driver and builds every part inside the Dask worker
process through :class:`whorl.TilePlan`, with the GIL released; ``subprocess`` runs the
``whorl`` binary (``$WHORL_BIN``, else ``whorl`` on the PATH) for each step instead, for
clusters whose workers have only the binary. Both write the same parts and the same OUT.
See docs/distributed.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

PART_MAGIC = b"WHORLPRT"
PART_END = b"WHORLEND"
PART_VERSION = 1
PART_HEADER_LEN = 64
PART_TRAILER_LEN = 16

#: Seconds a ``whorl plan`` or ``whorl assemble`` may take before the driver gives up.
STEP_TIMEOUT = 24 * 3600.0

#: The engines: build in the worker process through the bindings, or run the binary.
ENGINES = ("inprocess", "subprocess")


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


def extension_imports() -> bool:
    """Whether the compiled extension ``whorl._whorl`` imports here (the in-process engine)."""
    try:
        from . import _whorl  # noqa: F401
    except ImportError:
        return False
    return True


def parse_size(s: str) -> int:
    """A memory size as ``whorl plan --max-memory`` reads it: a number with an optional K, M,
    G or T (powers of 1024, case-insensitive, optionally followed by ``B`` or ``iB``)."""
    t = s.strip()
    for suffix in ("iB", "ib", "B", "b"):
        if t.endswith(suffix):
            t = t[: -len(suffix)]
            break
    mult = 1
    if t and t[-1].isalpha():
        mult = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}.get(t[-1].upper(), 0)
        t = t[:-1]
    bad = DriverError(f"--max-memory '{s}' is not a memory size: expected e.g. 8G, 512M, 64K or a byte count")
    if not mult or not t or not all(c.isdigit() or c == "." for c in t):
        raise bad
    try:
        v = float(t) * mult
    except ValueError:
        raise bad from None
    if not (1.0 <= v < 2.0**64):
        raise bad
    return int(v)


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


#: A task's threads: a count, task slots per worker host, or None (all cores).
Threads = Union[int, Dict[str, int], None]


def _worker_host() -> Optional[str]:
    """The host part of this Dask worker's address (None outside a worker)."""
    try:
        from distributed import get_worker

        address = get_worker().address
    except (ImportError, ValueError):
        return None
    host = address.split("://", 1)[-1].rsplit(":", 1)[0]
    return host.strip("[]")


def threads_here(threads: Threads) -> Optional[int]:
    """The threads a part's build uses on this worker: ``threads`` itself when it is a count;
    for a dict of task slots per host (the Dask threads of all the workers on that host, as
    the scheduler reports them), this machine's cores divided by the slots of its host, so
    that ``--nworkers 4 --nthreads 1`` on an 8-core machine builds on 2 threads per task."""
    if not isinstance(threads, dict):
        return threads
    slots = threads.get(_worker_host() or "")
    if not slots:
        return None
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(cores // slots, 1)


def _peak_rss_bytes() -> Optional[int]:
    """This process's peak resident memory so far (Linux reports KiB)."""
    try:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    except (OSError, ValueError):
        return None


def build_part_task(
    whorl: Optional[str], plan: str, a: int, b: int, parts_dir: str, threads: Threads = None
) -> Dict[str, object]:
    """The task: builds the part of tiles a..b of the plan file ``plan`` into ``parts_dir``
    on the worker. ``whorl`` is the binary's path for the subprocess engine (``whorl build
    --plan PLAN --tiles a..b --part-out DIR``), or None to build in this worker process
    through :meth:`whorl.TilePlan.build_part`. ``threads`` is the build's thread count, or
    a dict of Dask task slots per worker host (see :func:`threads_here`), or None (all
    cores). The part stays on the filesystem; the result is a few numbers about it."""
    threads = threads_here(threads)
    if whorl is None:
        return _build_part_inprocess(plan, a, b, parts_dir, threads)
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
        "threads": threads,
    }


def _build_part_inprocess(plan: str, a: int, b: int, parts_dir: str, threads: Optional[int]) -> Dict[str, object]:
    """The in-process engine's task: the plan file read on the worker, the part built in this
    process with the GIL released (the worker's other threads keep talking to the
    scheduler)."""
    from . import _whorl

    t0 = time.monotonic()
    part = _whorl.TilePlan.load(plan).build_part(a, b, parts_dir, threads=threads)
    return {
        "tiles": [a, b],
        "bytes": part["bytes"],
        "seconds": time.monotonic() - t0,
        "seconds_plan": part["plan_seconds"],
        # The worker process's peak so far: its largest part, not only this one.
        "peak_rss_bytes": _peak_rss_bytes(),
        "host": os.uname().nodename,
        "threads": threads,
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
    p.add_argument(
        "--compression",
        choices=("blosc", "zip", "active-mask", "none"),
        help="how the .vdb's value blocks are compressed (default blosc)",
    )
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
    p.add_argument(
        "--engine",
        choices=ENGINES,
        help="build in the worker processes through the bindings (inprocess, the default when "
        "whorl._whorl imports) or with the whorl binary (subprocess)",
    )
    p.add_argument("--threads", type=int, help="threads of each part's build (default: cores / workers on a local cluster)")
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
    if a.compression:
        cmd += ["--compression", a.compression]
    if tile_blocks is not None:
        cmd += ["--tile-blocks", str(tile_blocks)]
    elif a.max_memory:
        cmd += ["--max-memory", a.max_memory]
    return cmd


def _plan_inprocess(a: argparse.Namespace, plan: Path, tile_blocks: Optional[int]) -> Dict[str, object]:
    """``whorl plan`` through :meth:`whorl.TilePlan.make`: writes the plan file, returns its
    fields."""
    from . import _whorl
    from ._errors import WhorlError

    params = {}
    for kv in a.param:
        key, eq, value = kv.partition("=")
        if not eq or not key:
            raise DriverError(f"--param {kv}: expected KEY=VALUE")
        params[key] = value  # a string goes to the model as RON text, as on the command line
    kw: Dict[str, object] = {"voxel_size": a.voxel_size, "fog": a.fog, "half": a.half, "params": params}
    if a.params:
        kw["params_file"] = a.params
    if a.band is not None:
        kw["band"] = a.band
    if a.seed is not None:
        kw["seed"] = a.seed
    if a.compression:
        kw["compression"] = a.compression
    if tile_blocks is not None:
        kw["tile_blocks"] = tile_blocks
    elif a.max_memory:
        kw["max_memory"] = float(parse_size(a.max_memory))
    try:
        tp = _whorl.TilePlan.make(a.model, a.res, **kw)
        tp.save(str(plan))
    except (WhorlError, TypeError, OverflowError) as e:
        raise DriverError(f"planning {a.model} failed: {e}") from None
    return tp.to_dict()


def _assemble_inprocess(plan: Path, parts: List[str], output: Path, report: Optional[str]) -> None:
    """``whorl assemble`` through :meth:`whorl.TilePlan.assemble`; ``report`` gets the summary
    it returns (JSON), written atomically."""
    from . import _whorl
    from ._errors import WhorlError

    try:
        summary = _whorl.TilePlan.load(str(plan)).assemble(parts, str(output))
    except WhorlError as e:
        raise DriverError(f"assembling {output} failed: {e}") from None
    if report:
        tmp = f"{report}.tmp.{os.getpid()}"
        try:
            with open(tmp, "w") as f:
                json.dump(summary, f, indent=2)
            os.replace(tmp, report)
        except OSError as e:
            raise DriverError(f"writing the report {report} failed: {e}") from None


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
        # distributed always serves HTTP (health, metrics): on loopback, on a free port.
        dashboard_address="127.0.0.1:0",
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
    engine = a.engine or ("inprocess" if extension_imports() else "subprocess")
    if engine == "inprocess" and not extension_imports():
        raise DriverError("--engine inprocess: the extension whorl._whorl does not import here")
    # The task's first argument: the binary for the subprocess engine, None in-process.
    whorl = whorl_binary() if engine == "subprocess" else None

    def make_plan(tile_blocks: Optional[int]) -> Dict[str, object]:
        if whorl is None:
            return _plan_inprocess(a, plan, tile_blocks)
        _run_step(_plan_cmd(whorl, a, plan, tile_blocks), "whorl plan")
        return json.loads(plan.read_text())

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
        workers = client.scheduler_info(n_workers=-1).get("workers", {})
        nworkers = max(len(workers), 1)
        threads: Threads = a.threads
        if threads is None and cluster is not None:
            threads = max((os.cpu_count() or 1) // nworkers, 1)
        elif threads is None:
            # An existing cluster: each task divides its machine's cores by the task slots
            # of the workers on that machine.
            slots: Dict[str, int] = {}
            for w in workers.values():
                host = str(w.get("host", ""))
                slots[host] = slots.get(host, 0) + int(w.get("nthreads", 1) or 1)
            threads = slots

        p = make_plan(a.tile_blocks)
        # Without a tile size, the memory rule may give fewer tiles than the cluster can
        # build at once: plan again with smaller tiles (the bytes are the same).
        want = 4 * nworkers
        if a.tile_blocks is None and len(p["tiles"]) < want and p["tile_blocks"] > 1:
            k = max(1, math.ceil(p["cell_count"] / want))
            if k < p["tile_blocks"]:
                p = make_plan(k)
        n = len(p["tiles"])
        say(f"{p['name']}: {p['cell_count']} blocks in {n} tiles of up to {p['tile_blocks']}, "
            f"{nworkers} workers, engine {engine}, plan {time.monotonic() - t0:.1f} s")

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
                th = info.get("threads")
                th = f"{th} threads" if th else "all cores"
                say(f"part {finished}/{total}: tiles {r[0]}..{r[1]} on {info.get('host')} ({th}), "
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
    if whorl is None:
        _assemble_inprocess(plan, all_parts, output, a.report)
    else:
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
