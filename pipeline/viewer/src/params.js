// FAP state, the --values syntax of `headforge pose` (the URL hash) and the glb's target weights.
// A pose is {low: Float64Array(68) (FAP k at index k-1), viseme: [select1, select2, blend],
// expression: [select1, intensity1, select2, intensity2]} like headmodel.fap_values.FAPValues.

export const INTENSITY_MAX = 63;

export function neutralPose() {
  return { low: new Float64Array(68), viseme: [0, 0, 0], expression: [0, 0, 0, 0] };
}

export function copyPose(p) {
  return { low: Float64Array.from(p.low), viseme: p.viseme.slice(), expression: p.expression.slice() };
}

// meta: {faps: [{n, name, ...}], aliases: {alias: n}, visemes: [...], expressions: [...]}
export function fapNumber(meta, key) {
  const s = String(key).trim().toLowerCase();
  if (/^\d+$/.test(s)) {
    const n = Number(s);
    if (n >= 1 && n <= 68) return n;
    throw new Error(`FAP number ${n} out of range 1..68`);
  }
  for (const f of meta.faps) if (f.name === s) return f.n;
  if (s in meta.aliases) return meta.aliases[s];
  throw new Error(`unknown FAP '${key}' (expected a number 1..68 or a name such as open_jaw)`);
}

function selectNumber(names, text, what) {
  const s = String(text).trim().toLowerCase().replace(/^viseme_/, "");
  if (/^\d+$/.test(s) && Number(s) < names.length) return Number(s);
  const i = names.findIndex((n) => n.toLowerCase() === s);
  if (i < 0) throw new Error(`unknown ${what} '${text}' (expected one of ${names.slice(1).join(", ")})`);
  return i;
}

function amplitude(text, item) {
  if (!/^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/.test(text.trim())) throw new Error(`'${item}': '${text}' is not a number`);
  return Number(text);
}

function intensity(text, item) {
  const v = amplitude(text, item);
  if (v < 0 || v > INTENSITY_MAX) throw new Error(`'${item}': intensity must be 0..63, got ${text}`);
  return v;
}

// 'open_jaw=512,viseme=aa:ih:32,joy=40' -> a pose (neutral elsewhere); Error quoting the item
export function parseValues(meta, text) {
  const pose = neutralPose();
  const seen = new Set();
  for (const raw of decodeURIComponent(text).split(/[,&]/)) {
    const item = raw.trim();
    if (!item) continue;
    const eq = item.indexOf("=");
    if (eq < 0) throw new Error(`'${item}': expected NAME=VALUE`);
    const key = item.slice(0, eq).trim().toLowerCase();
    const value = item.slice(eq + 1).trim();
    if (key === "fap" || key === "view" || key === "frame") continue;   // page options, not parameters
    let id;
    if (key === "viseme" || key === "1") {
      const [a, b, blend] = value.split(":");
      const s1 = selectNumber(meta.visemes, a, "viseme");
      const s2 = b === undefined ? 0 : selectNumber(meta.visemes, b, "viseme");
      const w = blend !== undefined ? intensity(blend, item) : (b === undefined ? INTENSITY_MAX : 32);
      pose.viseme = [s1, s2, w]; id = "viseme";
    } else if (key === "expression" || key === "2") {
      const f = value.split(":");
      const e1 = selectNumber(meta.expressions, f[0], "expression");
      const i1 = f[1] !== undefined ? intensity(f[1], item) : INTENSITY_MAX;
      const e2 = f[2] !== undefined ? selectNumber(meta.expressions, f[2], "expression") : 0;
      const i2 = f[3] !== undefined ? intensity(f[3], item) : (f[2] !== undefined ? INTENSITY_MAX : 0);
      pose.expression = [e1, i1, e2, i2]; id = "expression";
    } else if (meta.expressions.slice(1).includes(key)) {
      pose.expression = [meta.expressions.indexOf(key), intensity(value, item), 0, 0]; id = "expression";
    } else if (meta.visemes.slice(1).some((v) => v.toLowerCase() === key.replace(/^viseme_/, ""))) {
      pose.viseme = [selectNumber(meta.visemes, key, "viseme"), 0, intensity(value, item)]; id = "viseme";
    } else {
      const n = fapNumber(meta, key);
      if (n < 3) throw new Error(`'${item}': FAP ${n} is set with viseme= / expression=`);
      pose.low[n - 1] = amplitude(value, item); id = n;
    }
    if (seen.has(id)) throw new Error(`${typeof id === "number" ? "FAP " + id : id} is given twice (at '${item}')`);
    seen.add(id);
  }
  return pose;
}

// the pose as the --values syntax (non-neutral parameters only)
export function formatValues(meta, pose) {
  const out = [];
  const v = pose.viseme, e = pose.expression;
  if (v[2] > 0 && v[0]) out.push(`viseme=${meta.visemes[v[0]]}:${meta.visemes[v[1]]}:${Math.round(v[2])}`);
  if (e[1] > 0 || e[3] > 0) {
    out.push(`expression=${meta.expressions[e[0]]}:${Math.round(e[1])}` +
             (e[3] > 0 ? `:${meta.expressions[e[2]]}:${Math.round(e[3])}` : ""));
  }
  for (let k = 2; k < 68; k++) if (pose.low[k]) out.push(`${meta.faps[k].name}=${+pose.low[k].toFixed(2)}`);
  return out.join(",");
}

// amplitude a target or drive record gets from a pose (headmodel.adt_eval.table_amplitudes)
export function recordAmplitude(meta, rec, pose) {
  if ("fap" in rec) return pose.low[rec.fap - 1] || 0;
  if ("viseme" in rec) {
    const sel = meta.visemes.indexOf(rec.viseme);
    const [s1, s2, blend] = pose.viseme;
    return blend * (s1 === sel) + (INTENSITY_MAX - blend) * (s2 === sel);
  }
  const sel = meta.expressions.indexOf(rec.expression);
  const [e1, i1, e2, i2] = pose.expression;
  return i1 * (e1 === sel) + i2 * (e2 === sel);
}

function recordParam(rec) {
  return "fap" in rec ? "f" + rec.fap : "viseme" in rec ? "v" + rec.viseme : "e" + rec.expression;
}

// per record: is it the outermost interval on its side (weight not clamped above 1)?
export function outerFlags(records) {
  const ends = new Set(records.map((r) => recordParam(r) + ":" + r.start));
  return records.map((r) => !ends.has(recordParam(r) + ":" + r.end));
}

// w = clamp((v - start) / (end - start), 0, 1), the outermost interval not clamped above
export function targetWeights(meta, records, outer, pose, out) {
  for (let i = 0; i < records.length; i++) {
    const r = records[i];
    const w = Math.max((recordAmplitude(meta, r, pose) - r.start) / (r.end - r.start), 0);
    out[i] = outer[i] ? w : Math.min(w, 1);
  }
  return out;
}
