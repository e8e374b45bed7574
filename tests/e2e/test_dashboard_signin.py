"""The sign-in link `mimiclab serve` prints, opened in a real Chromium with a profile on disk:
the dashboard signs in, and once the browser has closed and flushed its
files, no token is in its history, favicon or session files; only the code is, and it is spent.
A `#token=` link leaves the token in History, Favicons, Sessions/* and ukm_db (observed), so
this test fails on a tree whose link carries the token."""

import re
import shutil
import sys
from pathlib import Path

import httpx
from playwright.sync_api import expect, sync_playwright

from backend.testing import SYNTHETIC, Proc, free_port, service_env, wait_for

MIMICLAB = [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())"]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# where the dashboard keeps its token on purpose: the one part of the profile not scanned
KEPT = "Local Storage"


def first_start(home: Path) -> tuple[Proc, str, str, str]:
    """`serve` on a fresh home (the API only: no job needs to run); the process, its URL, the
    token and the sign-in link it printed."""
    port = free_port()
    env = service_env(home, None, None, port=port)
    proc = Proc([*MIMICLAB, "serve", "--no-worker"], env, home / "serve.log")
    url = f"http://127.0.0.1:{port}"

    def printed() -> re.Match | None:
        return re.search(
            r"^\s+(mlt_\S+)\n.*sign-in link.*?(http://\S+)$", proc.log.read_text(), re.M
        )

    def ready() -> bool:
        try:
            return httpx.get(f"{url}/api/ready", timeout=5).status_code == 200
        except httpx.HTTPError:
            return False

    try:
        found = wait_for(printed, 120, "the sign-in link", every=0.2)
        wait_for(ready, 120, "mimiclab serve to be ready", every=0.2)
    except TimeoutError:
        proc.stop(30)
        raise AssertionError(proc.tail(40)) from None
    return proc, url, found.group(1), found.group(2)


def profile_files(profile: Path) -> dict[str, bytes]:
    """Every file Chromium left in the profile, by path, but the dashboard's Local Storage."""
    return {
        str(f.relative_to(profile)): f.read_bytes()
        for f in sorted(profile.rglob("*"))
        if f.is_file() and KEPT not in f.relative_to(profile).parts
    }


def test_the_sign_in_link_leaves_no_token_in_the_browsers_history(tmp_path):
    assert CHROMIUM, "Chromium is needed: apt-get install -y chromium"
    proc, url, printed_token, link = first_start(tmp_path)
    try:
        assert "#code=mlc_" in link and printed_token not in link
        code = link.split("#code=", 1)[1]
        api = httpx.Client(base_url=url, timeout=30)
        mine = {"Authorization": f"Bearer {printed_token}"}
        body = {"kind": "synthetic", "config": SYNTHETIC, "name": "seen-by-the-dashboard"}
        job = api.post("/api/jobs", json=body, headers=mine)
        assert job.status_code == 201, job.text

        profile = tmp_path / "profile"
        urls: list[str] = []
        with sync_playwright() as p:
            browser = p.chromium.launch_persistent_context(
                str(profile),
                executable_path=CHROMIUM,
                args=[
                    "--no-sandbox",
                    "--disable-background-networking",
                    "--disable-component-update",
                ],
            )
            page = browser.new_page()
            page.on("request", lambda r: urls.append(r.url))
            page.goto(link)
            # signed in: the jobs page loaded the table from the API with the exchanged token
            expect(page.locator(f"tr[data-job='{job.json()['id']}']")).to_contain_text(
                "seen-by-the-dashboard"
            )
            assert "code=" not in page.url  # the address bar is cleaned at once
            held = page.evaluate("localStorage.getItem('mimiclab.token')")
            browser.close()  # Chromium writes History, Sessions... on the way out

        assert held and held.startswith("mlt_") and held != printed_token
        assert api.get("/api/jobs", headers={"Authorization": f"Bearer {held}"}).status_code == 200
        assert not any(t in u for u in urls for t in (held, printed_token)), "a token in a URL"

        files = profile_files(profile)
        named = [n for n in files if re.match(r"Default/(History|Favicons|Sessions/)", n)]
        origin = url.removeprefix("http://").encode()
        # the scan is not vacuous: the files the issue names are there and recorded the visit
        assert {"Default/History", "Default/Favicons"} <= set(named), sorted(files)
        assert any(n.startswith("Default/Sessions/") for n in named), sorted(files)
        assert all(origin in files[n] for n in named if files[n]), named
        for token in (held, printed_token):
            leaks = [n for n, data in files.items() if token.encode() in data]
            assert not leaks, f"a token is in {leaks}"
        # the code is in History (the link as visited) but spent: it signs nobody in again
        assert code.encode() in files["Default/History"]
        again = api.post("/api/auth/exchange", json={"code": code})
        assert again.status_code == 401, again.text
        api.close()
    finally:
        proc.stop(60)
