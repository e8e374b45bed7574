"""`mimiclab`: run the service (serve, worker, migrate), make tokens, and use it as a client."""

import argparse
import ctypes
import ctypes.util
import json
import os
import signal
import sys
from pathlib import Path

import yaml

from backend.settings import Settings


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="mimiclab", description="MimicLab service")
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser("serve", help="API + dashboard + one worker (embedded defaults)")
    serve.add_argument("--host", help="default $MIMICLAB_HOST or 127.0.0.1")
    serve.add_argument("--port", type=int, help="default $MIMICLAB_PORT or 8000")
    serve.add_argument("--no-worker", action="store_true", help="the API only")
    serve.set_defaults(func=cmd_serve)

    worker = sub.add_parser("worker", help="one Celery worker")
    worker.add_argument(
        "--queues",
        help="job queues to consume, comma-separated: cpu, gpu (default: both where torch sees "
        "a CUDA device, else cpu)",
    )
    worker.set_defaults(func=cmd_worker)
    sub.add_parser("migrate", help="bring the database schema up to date").set_defaults(
        func=cmd_migrate
    )

    prune = sub.add_parser(
        "prune", help="apply the checkpoint retention settings to every job's stored checkpoints"
    )
    prune.add_argument("--dry-run", action="store_true", help="say what would go, delete nothing")
    prune.set_defaults(func=cmd_prune)

    token = sub.add_parser("token", help="API tokens").add_subparsers(dest="action", required=True)
    create = token.add_parser("create", help="print a new token (its last line)")
    create.add_argument("--name", required=True)
    create.set_defaults(func=cmd_token_create)
    listing = token.add_parser("list", help="the tokens: id, name, prefix, created, last used")
    listing.add_argument("--all", action="store_true", help="revoked ones too")
    listing.set_defaults(func=cmd_token_list)
    revoke = token.add_parser("revoke", help="revoke a token; the API refuses it at once")
    revoke.add_argument("token", help="its id or the prefix `token list` shows (mlt_...)")
    revoke.set_defaults(func=cmd_token_revoke)

    def client_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--url", default=os.environ.get("MIMICLAB_URL"), help="$MIMICLAB_URL")
        p.add_argument("--token", default=os.environ.get("MIMICLAB_TOKEN"), help="$MIMICLAB_TOKEN")

    submit = sub.add_parser("submit", help="submit a job from a YAML file {kind, config, ...}")
    submit.add_argument("file", type=Path)
    submit.add_argument("--follow", action="store_true", help="stream metrics until it ends")
    submit.add_argument("--download", type=Path, metavar="DIR", help="then fetch its artifacts")
    client_args(submit)
    submit.set_defaults(func=cmd_submit)

    follow = sub.add_parser("follow", help="stream a job's metrics and state until it ends")
    follow.add_argument("job_id", type=int)
    client_args(follow)
    follow.set_defaults(func=cmd_follow)

    download = sub.add_parser("download", help="fetch a job's clips, checkpoints and metrics")
    download.add_argument("job_id", type=int)
    download.add_argument("-o", "--out", type=Path, default=None, help="default ./job<ID>")
    client_args(download)
    download.set_defaults(func=cmd_download)

    cancel = sub.add_parser("cancel", help="cancel a job")
    cancel.add_argument("job_id", type=int)
    client_args(cancel)
    cancel.set_defaults(func=cmd_cancel)

    sweep = sub.add_parser("sweep", help="sweeps: submit a sweep file, show a sweep")
    sweep_cmds = sweep.add_subparsers(dest="action", required=True)
    sweep_submit = sweep_cmds.add_parser("submit", help="submit a sweep file (docs/sweeps.md)")
    sweep_submit.add_argument("file", type=Path)
    client_args(sweep_submit)
    sweep_submit.set_defaults(func=cmd_sweep_submit)
    sweep_show = sweep_cmds.add_parser("show", help="a sweep's trials and its best one")
    sweep_show.add_argument("sweep_id", type=int)
    client_args(sweep_show)
    sweep_show.set_defaults(func=cmd_sweep_show)

    args = parser.parse_args(argv)
    from backend.client import ApiError

    try:
        return args.func(args) or 0
    except (ApiError, OSError, ValueError) as e:
        print(f"mimiclab: error: {e}", file=sys.stderr)
        return 2


# -- service -----------------------------------------------------------------------------
def _database(settings: Settings):
    from backend.db import Database

    db = Database.from_settings(settings)
    db.migrate()
    return db


def cmd_migrate(args) -> int:
    settings = Settings()
    _database(settings)
    print(f"database at head: {settings.db_url.split('@')[-1]}")
    return 0


def cmd_prune(args) -> int:
    from backend.retention import Retention, prune_all

    settings = Settings()
    db = _database(settings)
    with db.session() as s:
        deleted, freed = prune_all(s, Retention.from_settings(settings))
        if args.dry_run:
            s.rollback()
    verb = "would delete" if args.dry_run else "deleted"
    print(f"{verb} {deleted} checkpoints ({freed / 2**20:.1f} MiB)")
    return 0


def cmd_token_create(args) -> int:
    from backend.auth import create_token

    token = create_token(_database(Settings()), args.name)
    print(f"token {args.name!r} created; it is shown only this once:")
    print(token)
    return 0


def cmd_token_list(args) -> int:
    from backend.auth import list_tokens

    def when(at) -> str:
        return at.strftime("%Y-%m-%d %H:%M") if at else "-"

    print(f"{'id':>4}  {'name':<20} {'prefix':<12} {'created':<16}  {'last used':<16}  state")
    for t in list_tokens(_database(Settings()), include_revoked=args.all):
        state = f"revoked {when(t.revoked_at)}" if t.revoked_at else "active"
        print(
            f"{t.id:>4}  {printable(t.name)[:20]:<20} {t.prefix + '...':<12} "
            f"{when(t.created_at):<16}  "
            f"{when(t.last_used_at):<16}  {state}"
        )
    return 0


def printable(text: str) -> str:
    """`text` with its control and format characters escaped (\\x1b, \\u202e): a token's
    name cannot move the cursor or rewrite the terminal of whoever lists the tokens."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in text)


def cmd_token_revoke(args) -> int:
    from backend.auth import revoke_token

    token = revoke_token(_database(Settings()), args.token)
    print(f"token {token.id} ({token.name!r}, {token.prefix}...) revoked")
    return 0


def cmd_worker(args) -> int:
    if args.queues is not None:
        kinds = [k.strip() for k in args.queues.split(",") if k.strip()]
        if not kinds or any(k not in ("cpu", "gpu") for k in kinds):
            print(f"--queues: expected cpu, gpu or cpu,gpu; got {args.queues!r}", file=sys.stderr)
            return 2
        os.environ["MIMICLAB_WORKER_QUEUES"] = json.dumps(kinds)
    # the worker depends on backend, never the reverse: become `python -m worker` (same pid,
    # so signals and supervisors reach it as before) instead of importing it
    os.execv(sys.executable, [sys.executable, "-m", "worker"])


def cmd_serve(args) -> int:
    import uvicorn

    from backend.app import create_app
    from backend.auth import SIGNIN_CODE_TTL, count_tokens, create_signin_code, create_token
    from backend.ownership import SERVE_PID, mark_owner
    from backend.serving import WorkerKeeper
    from backend.sweeps import SweepDriver

    settings = Settings()
    if args.host:
        settings.host = args.host
    if args.port:
        settings.port = args.port
    db = _database(settings)
    if db.is_sqlite and count_tokens(db) == 0:  # embedded: one command to a usable service
        token = create_token(db, "first")
        print("no API token yet; created one (save it, it is shown only once):")
        print(f"    {token}")
        # the link carries a one-time code, not the token: a browser's history keeps it
        code = create_signin_code(db, "dashboard")
        minutes = SIGNIN_CODE_TTL.seconds // 60
        print(f"dashboard sign-in link (one use, {minutes} min): ", end="")
        print(f"http://{settings.host}:{settings.port}/#code={code}")
    app = create_app(settings, db)
    sweeps = SweepDriver(settings, db, app.state.queue)  # creates and prunes sweeps' trials
    sweeps.start()
    keeper = None
    if not args.no_worker:
        # the worker and all it starts carry this serve's identity: orphans are found by it
        mark_owner(SERVE_PID, settings.home)
        keeper = WorkerKeeper(settings, db, app.state.queue, preexec_fn=_die_with_parent)
        keeper.start()
        app.state.worker_keeper = keeper  # readiness includes the worker's
    print(f"MimicLab on http://{settings.host}:{settings.port}/ (home {settings.home})", flush=True)
    # uvicorn re-raises the SIGTERM it caught once it has shut down; with the default handler
    # that kills this process before `finally` could stop the worker.
    signal.signal(signal.SIGTERM, _exit_on_signal)
    try:
        # open live streams get 5 s to end, not forever: a shutdown must not hang on them
        uvicorn.run(app, host=settings.host, port=settings.port, timeout_graceful_shutdown=5)
    finally:
        sweeps.stop()
        if keeper is not None:
            keeper.stop()
    return 0


def _exit_on_signal(signum, _frame) -> None:
    raise SystemExit(128 + signum)


def _die_with_parent() -> None:
    """In the worker before exec: SIGTERM it if `serve` dies without stopping it (SIGKILL)."""
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


# -- client ------------------------------------------------------------------------------
def _client(args):
    from backend.client import Client

    settings = Settings()
    return Client(args.url or f"http://127.0.0.1:{settings.port}", args.token)


MAX_YAML_VALUES = 1 << 20  # more than a request body of the API could hold


def _expanded_values(node: yaml.Node, memo: dict[int, int]) -> int:
    """How many values the document under `node` has once its aliases are expanded (as JSON
    expands them), counted without expanding them; past MAX_YAML_VALUES, or for a node that
    contains itself, MAX_YAML_VALUES + 1."""
    if id(node) in memo:
        return memo[id(node)]
    memo[id(node)] = MAX_YAML_VALUES + 1  # until counted: a node inside itself is unbounded
    if isinstance(node, yaml.SequenceNode):
        children = node.value
    elif isinstance(node, yaml.MappingNode):
        children = [n for pair in node.value for n in pair]
    else:
        children = []
    total = 1
    for child in children:
        total += _expanded_values(child, memo)
        if total > MAX_YAML_VALUES:
            break
    memo[id(node)] = min(total, MAX_YAML_VALUES + 1)
    return memo[id(node)]


def load_job_file(path: Path):
    """The YAML document of `path`; its aliases may not expand it past MAX_YAML_VALUES
    values (a few hundred bytes of nested aliases would otherwise expand to gigabytes)."""
    loader = yaml.SafeLoader(path.read_text())
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _expanded_values(node, {}) > MAX_YAML_VALUES:
            raise ValueError(
                f"{path}: its aliases expand it past {MAX_YAML_VALUES} values (or into itself)"
            )
        return loader.construct_document(node)
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: {e}") from None
    finally:
        loader.dispose()


def cmd_submit(args) -> int:
    doc = load_job_file(args.file)
    if not isinstance(doc, dict) or "kind" not in doc:
        raise ValueError(f"{args.file}: expected a mapping with 'kind' and 'config'")
    client = _client(args)
    job = client.submit(doc)
    print(f"job {job['id']} submitted ({job['kind']})", flush=True)
    rc = _follow(client, job["id"]) if args.follow or args.download else 0
    if args.download:
        for path in client.download(job["id"], args.download):
            print(path)
    return rc


def cmd_follow(args) -> int:
    return _follow(_client(args), args.job_id)


def _follow(client, job_id: int) -> int:
    for event, data in client.events(job_id):
        if event == "metric":
            print(f"step {data['step']:>8}  {data['name']} = {data['value']:.6g}", flush=True)
        elif event == "state":
            print(f"job {job_id}: {data['state']}", flush=True)
    job = client.get(f"/api/jobs/{job_id}")
    print(f"job {job_id}: {job['state']}" + (f"\n{job['error']}" if job["error"] else ""))
    return 0 if job["state"] == "succeeded" else 1


def cmd_download(args) -> int:
    out = args.out or Path(f"job{args.job_id}")
    for path in _client(args).download(args.job_id, out):
        print(path)
    return 0


def cmd_sweep_submit(args) -> int:
    doc = load_job_file(args.file)
    if not isinstance(doc, dict) or "base" not in doc:
        raise ValueError(f"{args.file}: expected a sweep file: a mapping with 'base', 'space'...")
    sweep = _client(args).submit_sweep(doc)
    queued = [t["job_id"] for t in sweep["trial_list"] if t["job_id"] is not None]
    print(f"sweep {sweep['id']} submitted: {sweep['trials_total']} trials; jobs {queued} queued")
    return 0


def cmd_sweep_show(args) -> int:
    sweep = _client(args).get(f"/api/sweeps/{args.sweep_id}")
    print(f"sweep {sweep['id']} ({sweep['kind']}): {sweep['state']}, {sweep['trials']}")
    for t in sweep["trial_list"]:
        value = "-" if t["value"] is None else f"{t['value']:.6g}"
        pruned = f" pruned at {t['pruned_step']}" if t["pruned_step"] is not None else ""
        print(f"  #{t['number']:<4} job {t['job_id']}  {t['state']:<8} {value:>12}{pruned}  "
              f"{json.dumps(t['params'])} seed {t['seed']}")  # fmt: skip
    if sweep["best"]:
        print(f"best: trial {sweep['best']['number']} (job {sweep['best']['job_id']})")
    return 0


def cmd_cancel(args) -> int:
    job = _client(args).post(f"/api/jobs/{args.job_id}/cancel")
    print(json.dumps({k: job[k] for k in ("id", "state", "cancel_requested")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
