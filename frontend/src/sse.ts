// Server-Sent Events read with fetch, so the token goes in the Authorization header (an
// EventSource can only send cookies, and the token must never be in a URL).

export interface SseEvent {
  id?: string;
  event: string;
  data: string;
}

/** Incremental parser: feed it text as it arrives; it returns the events completed so far. */
export class SseParser {
  private buffer = "";
  private event: Partial<SseEvent> & { data?: string } = {};
  lastId: string | undefined;

  feed(chunk: string): SseEvent[] {
    this.buffer += chunk;
    const out: SseEvent[] = [];
    let nl: number;
    while ((nl = this.buffer.search(/\r\n|\n|\r/)) >= 0) {
      const line = this.buffer.slice(0, nl);
      const width = this.buffer.startsWith("\r\n", nl) ? 2 : 1;
      this.buffer = this.buffer.slice(nl + width);
      if (line === "") {
        if (this.event.data !== undefined) {
          out.push({ id: this.event.id, event: this.event.event ?? "message", data: this.event.data });
        }
        this.event = {};
        continue;
      }
      if (line.startsWith(":")) continue; // comment (keep-alive)
      const colon = line.indexOf(":");
      const field = colon < 0 ? line : line.slice(0, colon);
      let value = colon < 0 ? "" : line.slice(colon + 1);
      if (value.startsWith(" ")) value = value.slice(1);
      if (field === "data") this.event.data = this.event.data === undefined ? value : `${this.event.data}\n${value}`;
      else if (field === "event") this.event.event = value;
      else if (field === "id") this.event.id = this.lastId = value;
    }
    return out;
  }
}
