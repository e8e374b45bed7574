// A job kind's JSON schema (pydantic's, from GET /api/kinds) turned into form fields, the form's
// values into a config, a config back into form values (clone), and the API's 422 errors onto
// the fields they name.

type Schema = Record<string, any>;

export type ScalarType = "integer" | "number" | "string" | "boolean" | "enum" | "list" | "json";

export interface ScalarField {
  kind: "scalar";
  path: string[];
  title: string;
  description?: string;
  type: ScalarType;
  options?: string[];
  default?: unknown;
  nullable: boolean;
  required: boolean;
}

export interface ObjectField {
  kind: "object";
  path: string[];
  title: string;
  description?: string;
  /** may be null (pydantic's `X | None`): left out of the config while untouched */
  optional: boolean;
  fields: Field[];
}

export interface UnionField {
  kind: "union";
  path: string[];
  title: string;
  description?: string;
  /** the property whose value picks the option (pydantic's discriminator) */
  tag: string;
  options: { value: string; title: string; fields: Field[] }[];
}

export type Field = ScalarField | ObjectField | UnionField;
/** Form state: raw input per field path ("algo.gamma"), and each union's chosen option. */
export type FormValues = Record<string, string | boolean>;

export const key = (path: readonly string[]) => path.join(".");

function resolve(root: Schema, s: Schema): Schema {
  let out = s;
  while (out && typeof out.$ref === "string") {
    const name = out.$ref.replace(/^#\/\$defs\//, "");
    const target = root.$defs?.[name];
    if (!target) throw new Error(`schema: unknown reference ${out.$ref}`);
    const { $ref: _ref, ...rest } = out;
    out = { ...target, ...rest };
  }
  return out;
}

/** The property's own title, else its name in words (a referenced model's title is its class
 * name, "EnvConfig", which says less than the property "env"). */
function title(name: string, raw: Schema): string {
  return raw.title ?? name.replace(/_/g, " ").replace(/^./, (c) => c.toUpperCase());
}

/** A union without a discriminator mapping is still a tagged one when every branch is a model
 * fixing one common property (`const`, or an `enum` of values each picking that branch). */
function taggedBranches(root: Schema, branches: Schema[] | undefined): { tag: string; options: { value: string; schema: Schema }[] } | null {
  const models = (branches ?? []).filter((b) => b.type !== "null").map((b) => resolve(root, b));
  if (models.length < 2 || !models.every((m) => m.properties)) return null;
  const values = (m: Schema, p: string): string[] | null => {
    const prop = m.properties[p] && resolve(root, m.properties[p]);
    if (!prop) return null;
    if (prop.const !== undefined) return [String(prop.const)];
    return Array.isArray(prop.enum) ? prop.enum.map(String) : null;
  };
  for (const tag of Object.keys(models[0].properties)) {
    const per = models.map((m) => values(m, tag));
    if (per.some((v) => v === null)) continue;
    const all = per.flat() as string[];
    if (new Set(all).size !== all.length) continue; // a value must pick one branch
    return { tag, options: models.flatMap((m, i) => per[i]!.map((value) => ({ value, schema: m }))) };
  }
  return null;
}

function scalarType(s: Schema): ScalarType {
  if (Array.isArray(s.enum)) return "enum";
  if (s.type === "array") {
    const item = s.items ?? {};
    return item.type === "number" || item.type === "integer" || item.type === "string" ? "list" : "json";
  }
  if (s.type === "integer" || s.type === "number" || s.type === "string" || s.type === "boolean") return s.type;
  return "json";
}

function field(root: Schema, name: string, raw: Schema, path: string[], required: boolean): Field | null {
  let s = resolve(root, raw);
  let nullable = false;
  const branches: Schema[] | undefined = s.anyOf;
  if (branches) {
    const rest = branches.filter((b) => b.type !== "null");
    nullable = rest.length < branches.length;
    if (rest.length === 1) s = { ...resolve(root, rest[0]), ...s, anyOf: undefined };
  }
  if (s.const !== undefined) return null; // a union's tag: set by the option picked
  if (Array.isArray(s.oneOf) && s.discriminator?.propertyName) {
    const tag = s.discriminator.propertyName as string;
    const mapping = Object.entries(s.discriminator.mapping ?? {}) as [string, string][];
    // options in the schema's oneOf order (its first is the default), tags sharing a model kept
    const refs: string[] = s.oneOf.map((o: Schema) => o.$ref);
    mapping.sort((a, b) => refs.indexOf(a[1]) - refs.indexOf(b[1]));
    const options: UnionField["options"] = mapping.map(([value, ref]) => {
      const opt = resolve(root, { $ref: ref });
      const fields = objectFields(root, opt, path).filter((f) => f.path[f.path.length - 1] !== tag);
      return { value, title: opt.title ?? value, fields };
    });
    return { kind: "union", path, title: title(name, raw), description: s.description, tag, options };
  }
  const tagged = taggedBranches(root, s.oneOf ?? s.anyOf);
  if (tagged) {
    const options = tagged.options.map(({ value, schema }) => ({
      value,
      title: schema.title ?? value,
      fields: objectFields(root, schema, path).filter((f) => f.path[f.path.length - 1] !== tagged.tag),
    }));
    return { kind: "union", path, title: title(name, raw), description: s.description, tag: tagged.tag, options };
  }
  const t = s.type === "object" || (!s.type && s.properties) ? "object" : null;
  if (t && s.properties) {
    return { kind: "object", path, title: title(name, raw), description: s.description, optional: nullable, fields: objectFields(root, s, path) };
  }
  const type = scalarType(s);
  return {
    kind: "scalar",
    path,
    title: title(name, raw.title ? raw : s),
    description: s.description,
    type,
    options: type === "enum" ? s.enum.map(String) : undefined,
    default: s.default,
    nullable,
    required,
  };
}

function objectFields(root: Schema, s: Schema, path: string[]): Field[] {
  const required = new Set<string>(s.required ?? []);
  const out: Field[] = [];
  for (const [name, sub] of Object.entries(s.properties ?? {})) {
    const f = field(root, name, sub as Schema, [...path, name], required.has(name));
    if (f) out.push(f);
  }
  return out;
}

/** The fields of a config schema (a pydantic model's JSON schema). */
export function buildFields(schema: Schema): Field[] {
  return objectFields(schema, resolve(schema, schema), []);
}

function show(type: ScalarType, v: unknown): string | boolean {
  if (type === "boolean") return v === true;
  if (v === undefined || v === null) return "";
  if (type === "list" && Array.isArray(v)) return v.join(", ");
  if (type === "json" || typeof v === "object") return JSON.stringify(v);
  return String(v);
}

function get(obj: unknown, k: string): unknown {
  return obj !== null && typeof obj === "object" ? (obj as Record<string, unknown>)[k] : undefined;
}

/** Form values showing `config` (a job's, when cloning), the schema's defaults elsewhere. */
export function toValues(fields: Field[], config: unknown = {}, out: FormValues = {}): FormValues {
  for (const f of fields) {
    const name = f.path[f.path.length - 1];
    const v = get(config, name);
    if (f.kind === "scalar") out[key(f.path)] = show(f.type, v !== undefined ? v : f.default);
    else if (f.kind === "object") toValues(f.fields, v ?? {}, out);
    else {
      const chosen = String(get(v, f.tag) ?? f.options[0]?.value ?? "");
      out[key(f.path)] = chosen;
      // options can share fields (trpo and npg): the chosen one's values are written last
      for (const o of f.options) if (o.value !== chosen) toValues(o.fields, {}, out);
      for (const o of f.options) if (o.value === chosen) toValues(o.fields, v ?? {}, out);
    }
  }
  return out;
}

function parse(f: ScalarField, raw: string | boolean): unknown {
  if (f.type === "boolean") return raw === true;
  const text = String(raw).trim();
  if (text === "") return undefined; // unset: the schema's default applies
  if (f.nullable && text === "null") return null;
  if (f.type === "integer" || f.type === "number") {
    const n = Number(text);
    return Number.isFinite(n) ? n : text; // the API says what is wrong with it
  }
  if (f.type === "list") {
    return text.split(",").map((p) => p.trim()).filter(Boolean).map((p) => {
      const n = Number(p);
      return Number.isFinite(n) ? n : p;
    });
  }
  if (f.type === "json") {
    try {
      return JSON.parse(text);
    } catch {
      return text;
    }
  }
  return text;
}

/** Every scalar below shows its default (or nothing): the user has not filled the object in. */
function untouched(fields: Field[], values: FormValues): boolean {
  return fields.every((f) => {
    if (f.kind === "scalar") return (values[key(f.path)] ?? show(f.type, f.default)) === show(f.type, f.default);
    if (f.kind === "object") return untouched(f.fields, values);
    return untouched(f.options.flatMap((o) => o.fields), values);
  });
}

/** The config the form describes; empty fields are left out (their defaults apply). */
export function toConfig(fields: Field[], values: FormValues): Record<string, unknown> {
  const out: Record<string, unknown> = {};
  for (const f of fields) {
    const name = f.path[f.path.length - 1];
    if (f.kind === "scalar") {
      const v = parse(f, values[key(f.path)] ?? "");
      if (v !== undefined) out[name] = v;
    } else if (f.kind === "object") {
      if (f.optional && untouched(f.fields, values)) continue; // e.g. no warm start
      out[name] = toConfig(f.fields, values);
    } else {
      const chosen = String(values[key(f.path)] ?? f.options[0]?.value);
      const opt = f.options.find((o) => o.value === chosen) ?? f.options[0];
      out[name] = { ...(opt ? toConfig(opt.fields, values) : {}), [f.tag]: chosen };
    }
  }
  return out;
}

export interface ApiError {
  loc: (string | number)[];
  msg: string;
}

/** Every scalar field path of the form (a union's options included). */
export function fieldKeys(fields: Field[], out: string[] = []): string[] {
  for (const f of fields) {
    if (f.kind === "scalar") out.push(key(f.path));
    else if (f.kind === "object") fieldKeys(f.fields, out);
    else {
      out.push(key(f.path));
      for (const o of f.options) fieldKeys(o.fields, out);
    }
  }
  return out;
}

/** The API's 422 details placed on fields: loc ["body", "config", "algo", "ppo", "gamma"] is
 * field algo.gamma (pydantic puts a union's tag into the location). Errors naming no field of
 * the form are returned apart, to be shown above it. */
export function placeErrors(fields: Field[], detail: unknown): { byField: Record<string, string>; other: string[] } {
  const byField: Record<string, string> = {};
  const other: string[] = [];
  const keys = new Set(fieldKeys(fields));
  const list: ApiError[] = Array.isArray(detail) ? detail : [{ loc: [], msg: String(detail) }];
  for (const e of list) {
    let loc = (e.loc ?? []).map(String);
    if (loc[0] === "body") loc = loc.slice(1);
    if (loc[0] === "config") loc = loc.slice(1);
    const candidates = [loc];
    for (let i = 1; i < loc.length; i++) candidates.push([...loc.slice(0, i), ...loc.slice(i + 1)]);
    const hit = candidates.map((c) => c.join(".")).find((k) => keys.has(k));
    if (hit) byField[hit] = byField[hit] ? `${byField[hit]}; ${e.msg}` : e.msg;
    else other.push(loc.length ? `${loc.join(".")}: ${e.msg}` : e.msg);
  }
  return { byField, other };
}
