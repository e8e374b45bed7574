"""The service under concurrent load, on loopback, in both modes (`mimiclab serve` as a person
runs it: API + dashboard + its worker, as a subprocess).

Per mode (embedded: SQLite + filesystem transport; Redis + PostgreSQL), one burst each of:
- N concurrent `GET /api/jobs` for N in --reads (default 50, 100, 200);
- --submits concurrent `POST /api/jobs` (synthetic, 1 step), each with a unique name: how
  many were answered 201 and how many are stored (each must be stored exactly once);
- --uploads concurrent `POST /api/motions` of a shipped clip under unique names;
- --slow-bodies connections (half with a token, half without) trickling a 100 kB JSON body a
  byte every 0.5 s while 50 concurrent reads are timed: the reads' codes and latencies, and
  what the slow ones got (401 without a token, 408 after the body deadline with one);
- --streams live streams (SSE) of one running job, then 50 concurrent reads timed while they
  are open, and one stream more than the per-token limit (429);
- --ready-probes unauthenticated connections asking `/api/ready` each every --ready-every s
  (default 1; 0: back to back, a flood that any route would make): reads of `GET /api/jobs`
  one after another for 3 s (10 at least), timed alone (once the worker is idle) and then
  while the probes run, and the ratio of the two;
while a probe asks `/api/health` every 0.25 s throughout. Prints the status codes
("timeout" = no answer within --timeout s), p50/p99/max latency per burst, the health
probe's p50/max, and the load average; the last line is one JSON object.
Goal: 200 concurrent reads with 0 errors and p99 < 2 s; every submit answered and
stored exactly once; /api/health within 1 s throughout. And: neither slow bodies nor open
streams nor a crowd of readiness probes (300 made a read 14x slower) slow the reads down.
Run: .venv/bin/python bench/load.py [--reads 50,100,200] [--submits 50] [--uploads 10]
     [--slow-bodies 32] [--streams 200] [--ready-probes 300] [--ready-every 1];
     0 (or --reads "") skips a case.
"""

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
import uuid
from collections import Counter
from contextlib import AsyncExitStack
from pathlib import Path

import httpx
from sqlalchemy import create_engine, select

from backend.models import Job
from backend.testing import REDIS_URL, Proc, free_port, pg_database, service_env, wait_for

REPO = Path(__file__).resolve().parents[1]
MIMICLAB = [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())"]
CLIP = (REPO / "motions" / "humanoid3d_walk.txt").read_bytes()
# the readiness case times reads one after another for this long, and at least this many
READ_WINDOW_S, MIN_READS = 3.0, 10


def pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q / 100 * (len(ordered) - 1)))]


class Server:
    """`mimiclab serve` with its worker in a fresh home, and a token for it."""

    def __init__(self, home: Path, database_url: str | None, broker_url: str | None, **knobs):
        home.mkdir(parents=True)
        self.port = free_port()
        queue = f"mimiclab-load-{uuid.uuid4().hex[:8]}"
        self.env = service_env(home, database_url, broker_url, port=self.port, queue=queue, **knobs)
        self.url = f"http://127.0.0.1:{self.port}"
        self.db_url = database_url or f"sqlite:///{home / 'mimiclab.db'}"
        self.proc = Proc([*MIMICLAB, "serve"], self.env, home / "serve.log")
        wait_for(self._up, 120, "mimiclab serve to answer", every=0.2)
        out = subprocess.run(
            [*MIMICLAB, "token", "create", "--name", "load"],
            env=self.env,
            capture_output=True,
            text=True,
            check=True,
        )
        self.auth = {"Authorization": f"Bearer {out.stdout.strip().splitlines()[-1]}"}

    def _up(self) -> bool:
        try:
            return httpx.get(f"{self.url}/api/health", timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    def stop(self) -> None:
        self.proc.stop(90)


async def timed(client: httpx.AsyncClient, method: str, url: str, **kw) -> tuple[str, float]:
    t0 = time.perf_counter()
    try:
        r = await client.request(method, url, **kw)
        code = str(r.status_code)
    except httpx.TimeoutException:
        code = "timeout"
    except httpx.HTTPError as e:
        code = type(e).__name__
    return code, time.perf_counter() - t0


async def burst(server: Server, n: int, timeout: float, make) -> list[tuple[str, float]]:
    """n requests started together, each on its own connection."""
    limits = httpx.Limits(max_connections=n, max_keepalive_connections=0)
    async with httpx.AsyncClient(
        base_url=server.url, headers=server.auth, timeout=timeout, limits=limits
    ) as client:
        return await asyncio.gather(*(make(client, i) for i in range(n)))


async def health_probe(url: str, stop: asyncio.Event, out: list[float]) -> None:
    async with httpx.AsyncClient(base_url=url, timeout=30) as client:
        while not stop.is_set():
            code, dt = await timed(client, "GET", "/api/health")
            out.append(dt if code == "200" else float("inf"))
            await asyncio.sleep(0.25)


def summary(results: list[tuple[str, float]]) -> dict:
    times = [dt for _, dt in results]
    return {
        "codes": dict(sorted(Counter(c for c, _ in results).items())),
        "p50_s": round(pct(times, 50), 4),
        "p99_s": round(pct(times, 99), 4),
        "max_s": round(max(times), 4),
    }


async def run_mode(server: Server, args) -> dict:
    out: dict = {}
    stop, health = asyncio.Event(), []
    probe = asyncio.create_task(health_probe(server.url, stop, health))
    tag = uuid.uuid4().hex[:6]
    async with httpx.AsyncClient(base_url=server.url, headers=server.auth, timeout=60) as c:
        for i in range(20):  # a list worth reading
            body = {"kind": "synthetic", "config": {"steps": 1}, "name": f"seed-{tag}-{i}"}
            await timed(c, "POST", "/api/jobs", json=body)
    for n in args.reads:
        res = await burst(server, n, args.timeout, lambda c, i: timed(c, "GET", "/api/jobs"))
        out[f"reads_{n}"] = summary(res)
        print(f"  {n:>3} concurrent GET /api/jobs   {fmt(out[f'reads_{n}'])}", flush=True)

    if args.submits:
        out["submits"] = await submits(server, args, tag)
    if args.uploads:

        def upload(c, i):
            files = {"file": (f"load{tag}{i}.txt", CLIP)}
            return timed(c, "POST", "/api/motions", files=files)

        out["uploads"] = summary(await burst(server, args.uploads, args.timeout, upload))
        print(f"  {args.uploads:>3} concurrent uploads         {fmt(out['uploads'])}", flush=True)
    if args.ready_probes:
        out["ready_probes"] = await with_ready_probes(server, args)
    if args.slow_bodies:
        out["slow_bodies"] = await with_slow_bodies(server, args)
    if args.streams:
        out["streams"] = await with_streams(server, args)
    stop.set()
    await probe
    answered = [h for h in health if h != float("inf")]
    out["health"] = {
        "probes": len(health),
        "unanswered": len(health) - len(answered),  # no 200 within 30 s
        "p50_s": round(pct(answered, 50), 4),
        "max_answered_s": round(max(answered), 4) if answered else None,
        "over_1s": sum(h > 1.0 for h in health),
    }
    h = out["health"]
    print(
        f"  /api/health throughout: {h['probes']} probes, {h['unanswered']} unanswered,"
        f" p50 {h['p50_s'] * 1e3:.1f} ms, max answered {h['max_answered_s'] * 1e3:.1f} ms,"
        f" {h['over_1s']} over 1 s",
        flush=True,
    )
    return out


async def submits(server: Server, args, tag: str) -> dict:
    def submit(c, i):
        body = {"kind": "synthetic", "config": {"steps": 1}, "name": f"load-{tag}-{i}"}
        return timed(c, "POST", "/api/jobs", json=body)

    res = await burst(server, args.submits, args.timeout, submit)
    stored = await count_stored(server, f"load-{tag}-")
    out = {**summary(res), "stored": stored}
    print(
        f"  {args.submits:>3} concurrent submits         {fmt(out)}"
        f"  stored {sum(stored.values())} ({len(stored)} distinct names,"
        f" max {max(stored.values(), default=0)} per name)",
        flush=True,
    )
    return out


async def reads(server: Server, args) -> list[tuple[str, float]]:
    return await burst(server, 50, args.timeout, lambda c, i: timed(c, "GET", "/api/jobs"))


async def one_at_a_time(server: Server, args) -> list[tuple[str, float]]:
    """Reads of the job list in a row on one connection: the latency a person sees."""
    out, t0 = [], time.perf_counter()
    async with httpx.AsyncClient(
        base_url=server.url, headers=server.auth, timeout=args.timeout
    ) as c:
        while len(out) < MIN_READS or time.perf_counter() - t0 < READ_WINDOW_S:
            out.append(await timed(c, "GET", "/api/jobs"))
    return out


async def settle(server: Server) -> None:
    """Until the worker has no job left (two minutes at most): the earlier cases' jobs must
    not run during one of the two timings and not the other."""
    async with httpx.AsyncClient(base_url=server.url, headers=server.auth, timeout=60) as c:
        for _ in range(600):
            counts = (await c.get("/api/dashboard/jobs", params={"limit": 1})).json()["counts"]
            if not counts.get("queued") and not counts.get("running"):
                return
            await asyncio.sleep(0.2)


async def ready_prober(port: int, every: float, stop: asyncio.Event, codes: Counter) -> None:
    """`GET /api/ready` without a token on one kept-alive connection, `every` s apart (0: back
    to back); raw HTTP/1.1 so that 300 of them cost the client little of the server's cores."""
    try:
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
    except OSError:
        codes["refused"] += 1
        return
    try:
        while not stop.is_set():
            writer.write(b"GET /api/ready HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            status, length = await reader.readline(), 0
            while (line := await reader.readline()) not in (b"\r\n", b""):
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":", 1)[1])
            await reader.readexactly(length)
            codes[status.split(b" ")[1].decode() if status.startswith(b"HTTP/") else "closed"] += 1
            if every:
                await asyncio.sleep(every)
    except (ConnectionError, asyncio.IncompleteReadError):
        codes["closed"] += 1
    finally:
        writer.close()


async def with_ready_probes(server: Server, args) -> dict:
    await settle(server)
    alone = await one_at_a_time(server, args)
    stop, codes = asyncio.Event(), Counter()

    async def probe(i: int) -> None:
        await asyncio.sleep(i / args.ready_probes * args.ready_every)  # out of step
        await ready_prober(server.port, args.ready_every, stop, codes)

    probes = [asyncio.create_task(probe(i)) for i in range(args.ready_probes)]
    await asyncio.sleep(1 + args.ready_every)  # all of them connected and asking
    before, t0 = sum(codes.values()), time.perf_counter()
    probed = await one_at_a_time(server, args)
    rate = (sum(codes.values()) - before) / (time.perf_counter() - t0)
    stop.set()
    await asyncio.gather(*probes)
    out = {"alone": summary(alone), "probed": summary(probed), "probe_codes": dict(codes)}
    out["ratio"] = {q: round(out["probed"][q] / out["alone"][q], 2) for q in ("p50_s", "p99_s")}
    print(f"  {len(alone):>3} reads in a row, alone      {fmt(out['alone'])}", flush=True)
    print(
        f"  {len(probed):>3} reads in a row, {args.ready_probes} /api/ready probes"
        f" (each every {args.ready_every} s) {fmt(out['probed'])}"
        f"  ratio p50 {out['ratio']['p50_s']}x p99 {out['ratio']['p99_s']}x;"
        f" probes answered {dict(sorted(codes.items()))} ({rate:.0f}/s while timed)",
        flush=True,
    )
    return out


async def slow_body(port: int, auth: dict | None, stop: asyncio.Event) -> str:
    """A POST promising 100 kB of JSON, a byte every 0.5 s; the status it was answered."""
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    token = f"Authorization: {auth['Authorization']}\r\n" if auth else ""
    writer.write(
        f"POST /api/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n{token}Content-Type: application/json"
        "\r\nContent-Length: 100000\r\n\r\n{".encode()
    )
    answer = asyncio.ensure_future(reader.readline())
    try:
        while not answer.done() and not stop.is_set():
            writer.write(b" ")
            await asyncio.wait([answer], timeout=0.5)
        line = await asyncio.wait_for(answer, 30)
        return line.split(b" ")[1].decode() if line.startswith(b"HTTP/") else "closed"
    except (TimeoutError, ConnectionError):
        return "none"
    finally:
        answer.cancel()
        writer.close()


async def with_slow_bodies(server: Server, args) -> dict:
    stop = asyncio.Event()
    half = args.slow_bodies // 2
    slow = [
        asyncio.create_task(slow_body(server.port, server.auth if i < half else None, stop))
        for i in range(args.slow_bodies)
    ]
    await asyncio.sleep(1)  # all of them connected and trickling
    res = summary(await reads(server, args))
    stop.set()
    answered = Counter(await asyncio.gather(*slow))
    print(
        f"   50 reads, {args.slow_bodies} slow bodies    {fmt(res)}"
        f"  slow ones got {dict(sorted(answered.items()))}",
        flush=True,
    )
    return {**res, "slow_answered": dict(answered)}


async def with_streams(server: Server, args) -> dict:
    async with httpx.AsyncClient(base_url=server.url, headers=server.auth, timeout=60) as c:
        config = {"steps": 10_000_000, "work": 5, "checkpoint_every": 100_000}
        job = (await c.post("/api/jobs", json={"kind": "synthetic", "config": config})).json()
        for _ in range(600):  # until it runs (a minute at most)
            if (await c.get(f"/api/jobs/{job['id']}")).json()["state"] == "running":
                break
            await asyncio.sleep(0.1)
    url = f"/api/jobs/{job['id']}/metrics/stream"
    limits = httpx.Limits(max_connections=args.streams + 1, max_keepalive_connections=0)
    codes: Counter = Counter()
    async with AsyncExitStack() as stack:
        client = await stack.enter_async_context(
            httpx.AsyncClient(
                base_url=server.url, headers=server.auth, timeout=args.timeout, limits=limits
            )
        )

        async def drain(r: httpx.Response) -> None:
            async for _ in r.aiter_raw():
                pass

        drains = []
        for _ in range(args.streams + 1):  # the last one is over the limit
            r = await stack.enter_async_context(client.stream("GET", url))
            codes[str(r.status_code)] += 1
            if r.status_code == 200:
                drains.append(asyncio.create_task(drain(r)))
        await asyncio.sleep(2)
        res = summary(await reads(server, args))
        for task in drains:
            task.cancel()
    async with httpx.AsyncClient(base_url=server.url, headers=server.auth, timeout=60) as c:
        await c.post(f"/api/jobs/{job['id']}/cancel")
    print(
        f"   50 reads, {args.streams} open streams  {fmt(res)}"
        f"  streams {dict(sorted(codes.items()))}",
        flush=True,
    )
    return {**res, "stream_codes": dict(codes)}


async def count_stored(server: Server, prefix: str) -> dict[str, int]:
    """Jobs stored per submitted name, read from the database itself (the API may be down)."""
    # a plain engine, not the service's: its way of opening transactions is under test
    engine = create_engine(
        server.db_url, connect_args={"timeout": 120} if "sqlite" in server.db_url else {}
    )
    try:
        with engine.connect() as conn:
            names = conn.scalars(select(Job.name).where(Job.name.startswith(prefix))).all()
    finally:
        engine.dispose()
    return dict(Counter(names))


def fmt(s: dict) -> str:
    codes = " ".join(f"{k}x{v}" for k, v in s["codes"].items())
    return (
        f"p50 {s['p50_s'] * 1e3:7.1f} ms  p99 {s['p99_s'] * 1e3:7.1f} ms"
        f"  max {s['max_s'] * 1e3:7.1f} ms  [{codes}]"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reads", default="50,100,200", help="concurrency levels of the reads")
    ap.add_argument("--submits", type=int, default=50)
    ap.add_argument("--uploads", type=int, default=10)
    ap.add_argument("--slow-bodies", type=int, default=32, help="0: none")
    ap.add_argument("--streams", type=int, default=200, help="0: none")
    ap.add_argument("--ready-probes", type=int, default=300, help="0: none")
    ap.add_argument("--ready-every", type=float, default=1.0, help="s; 0: back to back")
    ap.add_argument("--timeout", type=float, default=30.0, help="client time-out per request")
    ap.add_argument("--modes", default="embedded,redis_pg")
    args = ap.parse_args()
    args.reads = [int(n) for n in args.reads.split(",") if n]
    results: dict = {"load_average_start": os.getloadavg()}
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}", flush=True)
    with tempfile.TemporaryDirectory() as tmp, pg_database() as pg_url:
        modes = {
            "embedded": (None, None),
            "redis_pg": (pg_url, f"{REDIS_URL}/13"),
        }
        for name in args.modes.split(","):
            db_url, broker = modes[name]
            print(f"== {name}", flush=True)
            # one token holds all the streams: the limit is their number, one more is refused
            knobs = {"sse_max_streams_per_token": max(args.streams, 1)}
            server = Server(Path(tmp) / name, db_url, broker, **knobs)
            try:
                results[name] = asyncio.run(run_mode(server, args))
            finally:
                server.stop()
    results["load_average_end"] = os.getloadavg()
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}", flush=True)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
