import { useState } from "preact/hooks";

export function SignIn({ message, onSignIn }: { message: string | null; onSignIn: (token: string) => void }) {
  const [value, setValue] = useState("");
  return (
    <div class="signin">
      <form
        class="card"
        onSubmit={(e) => {
          e.preventDefault();
          if (value.trim()) onSignIn(value.trim());
        }}
      >
        <h1><span class="logo">◆</span> MimicLab</h1>
        <p>Sign in with an API token. It stays in this browser and is sent only as a bearer header.</p>
        {message && <p class="error" role="alert">{message}</p>}
        <label for="token">API token</label>
        <input id="token" type="password" autocomplete="off" placeholder="mlt_…" value={value} onInput={(e) => setValue((e.target as HTMLInputElement).value)} />
        <button class="primary" type="submit">Sign in</button>
        <p class="hint">
          Create one with <code>mimiclab token create --name me</code>; <code>mimiclab serve</code> prints a one-time sign-in link on its first start.
        </p>
      </form>
    </div>
  );
}
