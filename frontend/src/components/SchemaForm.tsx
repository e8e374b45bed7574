// The fields of a job kind's schema as inputs, with pickers for motions (the library, and an
// upload or BVH import that selects what it stored) and policies, and the API's error beside
// the field it names.
import { useState } from "preact/hooks";
import type { Motion } from "../api";
import type { MotionOption } from "../motionimport";
import { motionReference } from "../motionimport";
import type { Field, FormValues, ScalarField } from "../schemaform";
import { key } from "../schemaform";
import { MotionUpload } from "./MotionUpload";

export interface Pickers {
  motions: MotionOption[];
  policies: { value: string; label: string }[];
  /** a motion uploaded from the picker joins the library */
  addMotion?: (m: Motion) => void;
}

interface Props {
  fields: Field[];
  values: FormValues;
  errors: Record<string, string>;
  pickers: Pickers;
  onChange: (k: string, v: string | boolean) => void;
  depth?: number;
}

const MOTION_FIELDS = new Set(["motion"]);
// fields naming a stored run or checkpoint (`job:ID`): policies, offline datasets and models
const POLICY_FIELDS = new Set(["source", "path", "checkpoint", "policy", "dataset", "dynamics"]);

function Scalar({ f, values, errors, pickers, onChange }: { f: ScalarField } & Omit<Props, "fields">) {
  const k = key(f.path);
  const name = f.path[f.path.length - 1];
  const err = errors[k];
  const id = `f-${k}`;
  const raw = values[k];
  let input;
  if (f.type === "boolean") {
    input = <input id={id} name={k} type="checkbox" checked={raw === true} onChange={(e) => onChange(k, (e.target as HTMLInputElement).checked)} />;
  } else if (f.type === "enum") {
    input = (
      <select id={id} name={k} value={String(raw ?? "")} onChange={(e) => onChange(k, (e.target as HTMLSelectElement).value)}>
        {!f.required && f.default === undefined && <option value="">(unset)</option>}
        {f.options!.map((o) => <option value={o}>{o}</option>)}
      </select>
    );
  } else {
    const list = MOTION_FIELDS.has(name) ? "pick-motions" : POLICY_FIELDS.has(name) && f.type === "string" ? "pick-policies" : undefined;
    const numeric = f.type === "integer" || f.type === "number";
    input = (
      <input
        id={id}
        name={k}
        type="text"
        inputMode={numeric ? "decimal" : undefined}
        list={list}
        class={numeric ? "num" : f.type === "json" ? "json" : ""}
        placeholder={f.default === undefined || f.default === null ? (f.required ? "required" : "unset") : ""}
        value={String(raw ?? "")}
        onInput={(e) => onChange(k, (e.target as HTMLInputElement).value)}
      />
    );
  }
  return (
    <div class={`field${err ? " invalid" : ""}`} data-field={k}>
      <label for={id}>
        {f.title}
        {f.required && <span class="req">*</span>}
      </label>
      <div class="control">
        {input}
        {f.description && <small class="hint">{f.description}</small>}
        {err && <small class="field-error" role="alert">{err}</small>}
        {MOTION_FIELDS.has(name) && (
          <MotionPickerUpload
            onUploaded={(m) => {
              pickers.addMotion?.(m);
              onChange(k, motionReference(m));
            }}
          />
        )}
      </div>
      {MOTION_FIELDS.has(name) && <datalist id="pick-motions">{pickers.motions.map((m) => <option value={m.value}>{m.label}</option>)}</datalist>}
      {POLICY_FIELDS.has(name) && (
        <datalist id="pick-policies">{pickers.policies.map((p) => <option value={p.value}>{p.label}</option>)}</datalist>
      )}
    </div>
  );
}

/** "Upload or import…" under the motion field: the new motion becomes the field's value. */
function MotionPickerUpload({ onUploaded }: { onUploaded: (m: Motion) => void }) {
  const [open, setOpen] = useState(false);
  if (!open) {
    return (
      <button type="button" class="link pick-upload" onClick={() => setOpen(true)}>
        upload or import a motion…
      </button>
    );
  }
  return <MotionUpload idPrefix="pickmotion" nested onUploaded={onUploaded} />;
}

/** Scalars first (in a grid), then nested groups; groups below the top are folded. */
export function SchemaForm(props: Props) {
  const { fields, values, errors, onChange, depth = 0 } = props;
  const scalars = fields.filter((f) => f.kind === "scalar") as ScalarField[];
  const groups = fields.filter((f) => f.kind !== "scalar");
  const hasError = (prefix: string) => Object.keys(errors).some((k) => k.startsWith(`${prefix}.`));
  return (
    <>
      {scalars.length > 0 && <div class="fields">{scalars.map((f) => <Scalar f={f} {...props} />)}</div>}
      {groups.map((f) => {
        const k = key(f.path);
        const open = depth === 0 || hasError(k);
        if (f.kind === "object") {
          return (
            <details class={`group depth${depth}`} open={open}>
              <summary>{f.title} <span class="muted">{f.fields.length} settings</span></summary>
              {f.description && <p class="hint">{f.description}</p>}
              <SchemaForm {...props} fields={f.fields} depth={depth + 1} />
            </details>
          );
        }
        if (f.kind !== "union") return null;
        const chosen = String(values[k] ?? f.options[0]?.value);
        const opt = f.options.find((o) => o.value === chosen) ?? f.options[0];
        return (
          <details class={`group depth${depth}`} open={open}>
            <summary>
              {f.title}{" "}
              <select name={k} aria-label={`${f.title} ${f.tag}`} value={chosen} onClick={(e) => e.stopPropagation()} onChange={(e) => onChange(k, (e.target as HTMLSelectElement).value)}>
                {f.options.map((o) => <option value={o.value}>{o.value}</option>)}
              </select>{" "}
              <span class="muted">{opt?.fields.length ?? 0} settings</span>
            </summary>
            {opt && <SchemaForm {...props} fields={opt.fields} depth={depth + 1} />}
          </details>
        );
      })}
    </>
  );
}
