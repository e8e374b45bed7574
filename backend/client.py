"""A small REST client for the `mimiclab` command: submit, follow, download."""

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx

from mimic.atomic import save_atomic


class ApiError(Exception):
    pass


class Client:
    def __init__(self, url: str, token: str | None, timeout: float = 30.0):
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(base_url=url.rstrip("/"), headers=headers, timeout=timeout)

    def _check(self, r: httpx.Response) -> httpx.Response:
        if r.status_code >= 400:
            try:
                detail = r.json().get("detail", r.text)
            except ValueError:
                detail = r.text
            raise ApiError(f"{r.request.method} {r.request.url.path}: {r.status_code} {detail}")
        return r

    def _check_stream(self, r: httpx.Response) -> None:
        if r.status_code >= 400:
            r.read()
            self._check(r)

    def get(self, path: str, **kw) -> Any:
        return self._check(self.http.get(path, **kw)).json()

    def post(self, path: str, body: dict[str, Any] | None = None) -> Any:
        return self._check(self.http.post(path, json=body or {})).json()

    def submit(self, doc: dict[str, Any]) -> dict[str, Any]:
        return self.post("/api/jobs", doc)

    def submit_sweep(self, doc: dict[str, Any]) -> dict[str, Any]:
        return self.post("/api/sweeps", doc)

    def events(self, job_id: int) -> Iterator[tuple[str, dict[str, Any]]]:
        """(event, data) from the job's live stream until it ends; reconnects with
        Last-Event-ID so no metric row is missed or repeated."""
        last: str | None = None
        while True:
            headers = {"Last-Event-ID": last} if last else {}
            with self.http.stream(
                "GET", f"/api/jobs/{job_id}/metrics/stream", headers=headers, timeout=None
            ) as r:
                self._check_stream(r)
                event, data, ident = "message", "", None
                try:
                    for line in r.iter_lines():
                        if line == "":
                            if data:
                                if ident is not None:
                                    last = ident
                                yield event, json.loads(data)
                                if event == "end":
                                    return
                            event, data, ident = "message", "", None
                        elif line.startswith("event:"):
                            event = line[6:].strip()
                        elif line.startswith("data:"):
                            data += line[5:].strip()
                        elif line.startswith("id:"):
                            ident = line[3:].strip()
                except httpx.TransportError:
                    continue  # reconnect after Last-Event-ID

    def download(self, job_id: int, out: Path) -> list[Path]:
        out.mkdir(parents=True, exist_ok=True)
        written = []
        detail = self.get(f"/api/jobs/{job_id}")
        (out / "job.json").write_text(json.dumps(detail, indent=2))
        written.append(out / "job.json")
        for clip in self.get(f"/api/jobs/{job_id}/clips"):
            path = out / "clips" / f"{clip['name']}.mp4"
            written.append(self._fetch(clip["video_url"], path))
            if clip["poster_url"]:
                written.append(self._fetch(clip["poster_url"], path.with_suffix(".png")))
        for ckpt in self.get(f"/api/jobs/{job_id}/checkpoints"):
            written.append(
                self._fetch(ckpt["download_url"], out / "checkpoints" / ckpt["filename"])
            )
        metrics = self.get(f"/api/jobs/{job_id}/metrics", params={"max_points": 20000})
        (out / "metrics.json").write_text(json.dumps(metrics))
        written.append(out / "metrics.json")
        return written

    def _fetch(self, url: str, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)

        def download(tmp: Path) -> None:
            with self.http.stream("GET", url) as r:
                self._check_stream(r)
                with tmp.open("wb") as f:
                    for chunk in r.iter_bytes():
                        f.write(chunk)

        save_atomic(path, download)
        return path
