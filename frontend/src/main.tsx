// The dashboard shell: sign-in, navigation and the page for the current #/route.
import { render } from "preact";
import { useEffect, useState } from "preact/hooks";
import { Unauthorized, exchangeCode, get, setToken, token } from "./api";
import { ComparePage } from "./pages/Compare";
import { JobPage } from "./pages/Job";
import { JobsPage } from "./pages/Jobs";
import { MotionPage, MotionsPage } from "./pages/Motions";
import { PoliciesPage } from "./pages/Policies";
import { SignIn } from "./pages/SignIn";
import { SubmitPage } from "./pages/Submit";
import { SweepPage } from "./pages/Sweep";
import { SweepsPage } from "./pages/Sweeps";
import { WorkersPage } from "./pages/Workers";
import "./style.css";
import { go, useRoute } from "./util";

// A sign-in link (#code=...&next=/jobs/3) carries a one-time code: it leaves the address bar
// at once and is exchanged for a token, so a browser's history keeps only a spent code.
function takeLinkCode(): { code: string } | null {
  const m = location.hash.match(/^#code=([^&]+)(?:&next=(.*))?$/);
  if (!m) return null;
  history.replaceState(null, "", `${location.pathname}#${m[2] ? decodeURIComponent(m[2]) : "/"}`);
  return { code: decodeURIComponent(m[1]) };
}

// #token=...&next=... (scripts and tests): kept, and dropped from the address bar.
function takeLinkToken(): void {
  const m = location.hash.match(/^#token=([^&]+)(?:&next=(.*))?$/);
  if (!m) return;
  setToken(decodeURIComponent(m[1]));
  history.replaceState(null, "", `${location.pathname}#${m[2] ? decodeURIComponent(m[2]) : "/"}`);
}

const NAV = [
  ["jobs", "Jobs"],
  ["submit", "Submit"],
  ["compare", "Compare"],
  ["sweeps", "Sweeps"],
  ["motions", "Motions"],
  ["policies", "Policies"],
  ["workers", "Workers"],
];

function App() {
  const route = useRoute();
  const [signedIn, setSignedIn] = useState(!!token());
  const [refused, setRefused] = useState<string | null>(null);

  useEffect(() => {
    if (!linkCode) return;
    exchangeCode(linkCode.code).then(
      (t) => { setToken(t); setRefused(null); setSignedIn(true); },
      () => setRefused("That sign-in link was used already or has expired; paste a token."),
    );
  }, []);

  useEffect(() => {
    if (!signedIn) return;
    get("/api/workers").catch((e) => {
      if (e instanceof Unauthorized) {
        setToken(null);
        setSignedIn(false);
        setRefused("That token was refused; paste another.");
      }
    });
  }, [signedIn]);

  useEffect(() => {
    const on = (e: PromiseRejectionEvent) => {
      if (e.reason instanceof Unauthorized) {
        setToken(null);
        setSignedIn(false);
        setRefused("The API refused the token (revoked?); sign in again.");
      }
    };
    addEventListener("unhandledrejection", on);
    return () => removeEventListener("unhandledrejection", on);
  }, []);

  if (!signedIn) {
    return <SignIn message={refused} onSignIn={(t) => { setToken(t); setRefused(null); setSignedIn(true); }} />;
  }
  const [page, arg] = route.path;
  let body;
  if (page === "jobs" && arg) body = <JobPage id={Number(arg)} query={route.query} />;
  else if (page === "submit") body = <SubmitPage query={route.query} />;
  else if (page === "compare") body = <ComparePage query={route.query} />;
  else if (page === "motions" && arg) body = <MotionPage name={arg} />;
  else if (page === "motions") body = <MotionsPage />;
  else if (page === "policies") body = <PoliciesPage />;
  else if (page === "workers") body = <WorkersPage />;
  else if (page === "sweeps" && arg) body = <SweepPage id={Number(arg)} />;
  else if (page === "sweeps") body = <SweepsPage />;
  else body = <JobsPage query={route.query} />;
  const current = page ?? "jobs";
  return (
    <>
      <header class="top">
        <a class="brand" href="#/jobs">
          <span class="logo">◆</span> MimicLab
        </a>
        <nav>
          {NAV.map(([p, label]) => (
            <a href={`#/${p}`} class={current === p ? "active" : ""}>{label}</a>
          ))}
        </nav>
        <span class="spacer" />
        <a class="muted" href="/api/openapi.json">API</a>
        <button
          type="button"
          id="signout"
          onClick={() => {
            setToken(null);
            setSignedIn(false);
            go("/");
          }}
        >
          Sign out
        </button>
      </header>
      <main>{body}</main>
    </>
  );
}

const linkCode = takeLinkCode();
takeLinkToken();
render(<App />, document.getElementById("app")!);
