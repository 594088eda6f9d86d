// ASCII .fap streams (headmodel/formats/fap.py's reader, 'hold' policy): header
// '<version> <name> <fps> <nFrames>', then per frame a mask line (68 or Greta's 69 entries)
// and a value line (frame number, the masked values; FAP 1 takes 4 fields, FAP 2 six, or one
// int each in Greta's form).  A FAP not sent in a frame keeps its last value (0 before).

function tokenLines(text) {
  const out = [];
  text.split(/\r\n|\r|\n/).forEach((raw, i) => {
    const line = raw.replace(/(^|\s)#.*$/, "");
    if (line.trim()) out.push([i + 1, line.trim().split(/\s+/)]);
  });
  return out;
}

// {name, fps, nFrames, low: [Float64Array(68)] per frame, viseme: [[3]], expression: [[4]]}
export function parseFap(text, source = "<text>") {
  const lines = tokenLines(text);
  const fail = (no, msg) => { throw new Error(`${source}:${no}: ${msg}`); };
  if (!lines.length) fail(1, "empty FAP file: expected the header '<version> <name> <fps> <nFrames>'");
  const [hno, head] = lines[0];
  if (head.length < 3 || head[0].split(".")[0] !== "2") fail(hno, "expected the header '<version> <name> <fps> <nFrames>' with version 2.x");
  const fps = Number(head[head.length - 2]);
  if (!(fps > 0 && isFinite(fps))) fail(hno, `the frame rate must be a positive number, got '${head[head.length - 2]}'`);
  const records = [];
  for (let k = 1; k < lines.length; k += 2) {
    const [mno, mask] = lines[k];
    if (mask.length !== 68 && mask.length !== 69) fail(mno, `expected a mask line of 68 entries 0/1, got ${mask.length}`);
    if (mask.some((t) => t !== "0" && t !== "1")) fail(mno, "mask entries must be 0 or 1");
    if (k + 1 >= lines.length) fail(mno, "the file ends after a mask line");
    const [vno, vals] = lines[k + 1];
    const bits = mask.map((t) => t === "1");
    const nums = vals.map(Number);
    if (nums.some((x) => !isFinite(x))) fail(vno, "expected numbers");
    const nLow = bits.slice(2, 68).filter(Boolean).length;
    const extra = bits.length > 68 && bits[68] ? 1 : 0;
    const nx = nLow + 4 * bits[0] + 6 * bits[1] + extra;
    const ng = nLow + (+bits[0]) + (+bits[1]) + extra;
    let greta;
    if (nums.length - 1 === nx) greta = false;
    else if (bits.length > 68 && nums.length - 1 === ng) greta = true;
    else fail(vno, `expected ${nx} values after the frame number, got ${nums.length - 1}`);
    let p = 1;
    const rec = { frame: nums[0], bits, low: new Float64Array(68).fill(NaN), viseme: null, expression: null };
    if (bits[0]) { rec.viseme = greta ? [nums[p], 0, 63] : nums.slice(p, p + 3); p += greta ? 1 : 4; }
    if (bits[1]) { rec.expression = greta ? [nums[p], 63, 0, 0] : nums.slice(p, p + 4); p += greta ? 1 : 6; }
    for (let f = 2; f < 68; f++) if (bits[f]) rec.low[f] = nums[p++];
    if (records.length && rec.frame <= records[records.length - 1].frame) fail(vno, "frame numbers must increase");
    records.push(rec);
  }
  const first = records.length ? records[0].frame : 0;
  const n = records.length ? records[records.length - 1].frame - first + 1 : 0;
  const low = [], viseme = [], expression = [];
  let curLow = new Float64Array(68), curVis = [0, 0, 0], curExp = [0, 0, 0, 0];
  let r = 0;
  for (let i = 0; i < n; i++) {
    if (r < records.length && records[r].frame - first === i) {
      const rec = records[r++];
      curLow = Float64Array.from(curLow);
      for (let f = 2; f < 68; f++) if (!isNaN(rec.low[f])) curLow[f] = rec.low[f];
      if (rec.viseme) curVis = rec.viseme;
      if (rec.expression) curExp = rec.expression;
    }
    low.push(curLow); viseme.push(curVis); expression.push(curExp);
  }
  return { name: head.slice(1, -2).join(" "), fps, nFrames: n, low, viseme, expression };
}

export function streamPose(stream, i) {
  const k = Math.max(0, Math.min(stream.nFrames - 1, i));
  return { low: stream.low[k], viseme: stream.viseme[k], expression: stream.expression[k] };
}
