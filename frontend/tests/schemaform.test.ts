import { describe, expect, it } from "vitest";
import { buildFields, placeErrors, toConfig, toValues } from "../src/schemaform";
import type { ScalarField, UnionField } from "../src/schemaform";

// the shape pydantic 2 writes for the train kind: $defs, a tagged union, optional fields
const SCHEMA = {
  title: "TrainConfig",
  type: "object",
  additionalProperties: false,
  required: ["env"],
  properties: {
    env: { $ref: "#/$defs/EnvConfig" },
    algo: {
      discriminator: { propertyName: "name", mapping: { ppo: "#/$defs/PPO", trpo: "#/$defs/TRPO", npg: "#/$defs/TRPO" } },
      oneOf: [{ $ref: "#/$defs/PPO" }, { $ref: "#/$defs/TRPO" }],
    },
    iterations: { type: "integer", default: 100, minimum: 1, title: "Iterations" },
    max_wall_time_s: { anyOf: [{ type: "number", exclusiveMinimum: 0 }, { type: "null" }], default: null },
    device: { enum: ["cpu", "cuda"], default: "cpu", type: "string" },
    hidden: { type: "array", items: { type: "integer" }, default: [64, 64] },
  },
  $defs: {
    EnvConfig: {
      type: "object",
      properties: {
        id: { type: "string", default: "InvertedPendulum-v5" },
        kwargs: { type: "object", additionalProperties: true },
        render: { type: "boolean", default: false },
      },
    },
    PPO: { type: "object", properties: { name: { const: "ppo", default: "ppo" }, gamma: { type: "number", default: 0.95 } } },
    TRPO: { type: "object", properties: { name: { enum: ["trpo", "npg"], default: "trpo" }, max_kl: { type: "number", default: 0.01 } } },
  },
};

describe("schema -> form", () => {
  const fields = buildFields(SCHEMA);

  it("makes nested fields with types, defaults and the union's options", () => {
    expect(fields.map((f) => f.path.join("."))).toEqual(["env", "algo", "iterations", "max_wall_time_s", "device", "hidden"]);
    const algo = fields[1] as UnionField;
    expect(algo.kind).toBe("union");
    expect(algo.options.map((o) => o.value)).toEqual(["ppo", "trpo", "npg"]);
    expect(algo.options[0].fields.map((f) => f.path.join("."))).toEqual(["algo.gamma"]);
    const wall = fields[3] as ScalarField;
    expect([wall.type, wall.nullable]).toEqual(["number", true]);
    expect((fields[4] as ScalarField).options).toEqual(["cpu", "cuda"]);
    expect((fields[5] as ScalarField).type).toBe("list");
  });

  it("fills in defaults and turns the values back into a config", () => {
    const values = toValues(fields);
    expect(values["iterations"]).toBe("100");
    expect(values["algo"]).toBe("ppo");
    expect(values["env.render"]).toBe(false);
    expect(values["hidden"]).toBe("64, 64");
    values["algo"] = "npg";
    values["algo.max_kl"] = "0.02";
    values["env.kwargs"] = '{"motion": "walk"}';
    values["env.render"] = true;
    expect(toConfig(fields, values)).toEqual({
      env: { id: "InvertedPendulum-v5", kwargs: { motion: "walk" }, render: true },
      algo: { name: "npg", max_kl: 0.02 },
      iterations: 100,
      device: "cpu",
      hidden: [64, 64],
    });
  });

  it("prefills from a job's config (clone) and keeps what it does not show", () => {
    const values = toValues(fields, { algo: { name: "trpo", max_kl: 0.5 }, iterations: 7, hidden: [8] });
    expect(values["algo"]).toBe("trpo");
    expect(values["algo.max_kl"]).toBe("0.5");
    expect(values["iterations"]).toBe("7");
    expect(toConfig(fields, values).hidden).toEqual([8]);
  });

  it("sends a value it cannot parse as typed, for the API to name", () => {
    const values = toValues(fields);
    values["iterations"] = "ten";
    expect(toConfig(fields, values).iterations).toBe("ten");
  });

  it("puts the API's errors beside the fields they name", () => {
    const detail = [
      { loc: ["body", "config", "iterations"], msg: "Input should be greater than or equal to 1" },
      { loc: ["body", "config", "algo", "ppo", "gamma"], msg: "Input should be less than 1" },
      { loc: ["body", "kind"], msg: "unknown job kind" },
    ];
    const { byField, other } = placeErrors(fields, detail);
    expect(byField).toEqual({
      iterations: "Input should be greater than or equal to 1",
      "algo.gamma": "Input should be less than 1",
    });
    expect(other).toEqual(["kind: unknown job kind"]);
    expect(placeErrors(fields, "no such motion").other).toEqual(["no such motion"]);
  });
});

describe("a union without a discriminator mapping", () => {
  it("is picked by the property every branch fixes", () => {
    const schema = {
      type: "object",
      properties: {
        env: { anyOf: [{ $ref: "#/$defs/Imitate" }, { $ref: "#/$defs/Gym" }] },
      },
      $defs: {
        Imitate: { type: "object", title: "Imitate", properties: { id: { const: "mimic/HumanoidImitate-v0" }, motion: { type: "string", default: "walk" } } },
        Gym: { type: "object", title: "Gym", properties: { id: { enum: ["Hopper-v5", "Walker2d-v5"] }, kwargs: { type: "object" } } },
      },
    };
    const [env] = buildFields(schema) as UnionField[];
    expect(env.kind).toBe("union");
    expect(env.tag).toBe("id");
    expect(env.options.map((o) => o.value)).toEqual(["mimic/HumanoidImitate-v0", "Hopper-v5", "Walker2d-v5"]);
    const values = toValues([env], { env: { id: "Hopper-v5", kwargs: { a: 1 } } });
    expect(toConfig([env], values)).toEqual({ env: { id: "Hopper-v5", kwargs: { a: 1 } } });
    values["env"] = "mimic/HumanoidImitate-v0";
    expect(toConfig([env], values)).toEqual({ env: { id: "mimic/HumanoidImitate-v0", motion: "walk" } });
  });
});

describe("an optional section (X | None, as train's warm_start)", () => {
  const schema = {
    type: "object",
    properties: {
      iterations: { type: "integer", default: 100 },
      warm_start: { anyOf: [{ $ref: "#/$defs/WarmStart" }, { type: "null" }], default: null },
    },
    $defs: {
      WarmStart: {
        type: "object",
        required: ["policy"],
        properties: { policy: { type: "string" }, critic_iterations: { type: "integer", default: 10 } },
      },
    },
  };
  const fields = buildFields(schema);

  it("stays out of the config while untouched, a clone of a run without it included", () => {
    expect(toConfig(fields, toValues(fields))).toEqual({ iterations: 100 });
    expect(toConfig(fields, toValues(fields, { iterations: 5, warm_start: null }))).toEqual({ iterations: 5 });
  });

  it("goes in once any of its fields is filled in", () => {
    const values = toValues(fields);
    values["warm_start.policy"] = "policy:walk";
    expect(toConfig(fields, values)).toEqual({ iterations: 100, warm_start: { policy: "policy:walk", critic_iterations: 10 } });
    const only = toValues(fields);
    only["warm_start.critic_iterations"] = "3"; // the API then says the policy is missing
    expect(toConfig(fields, only)).toEqual({ iterations: 100, warm_start: { critic_iterations: 3 } });
  });
});
