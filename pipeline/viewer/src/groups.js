// The slider groups of the page, by FAP name (MPEG-4's FAP groups, split the way a face reads).
export const GROUPS = ["jaw", "lips", "cheeks", "eyes", "eyelids", "brows", "nose", "ears", "head", "tongue"];

export function fapGroup(name) {
  if (name.includes("tongue")) return "tongue";
  if (name.includes("eyelid")) return "eyelids";
  if (name.includes("eyebrow")) return "brows";
  if (name.includes("eyeball") || name.includes("pupil")) return "eyes";
  if (name.includes("cheek")) return "cheeks";
  if (name.includes("nose") || name.includes("nostril")) return "nose";
  if (name.endsWith("_ear")) return "ears";
  if (name.startsWith("head_")) return "head";
  if (name.includes("jaw") || name.includes("chin")) return "jaw";
  return "lips";
}

// pose-independent range of a slider: the model's outermost borders, the usable (Greta) range,
// or a rotation range for angle units (1e-5 rad per AU) where neither says
export function sliderRange(fap, borders) {
  let lo = borders ? borders[0] : 0, hi = borders ? borders[1] : 0;
  if (fap.min !== null) lo = Math.min(lo, fap.min);
  if (fap.max !== null) hi = Math.max(hi, fap.max);
  if (fap.unit === "AU" && hi - lo < 20000) { lo = Math.min(lo, -50000); hi = Math.max(hi, 50000); }
  if (hi === lo) { lo = -1000; hi = 1000; }
  if (!fap.bidirectional && lo >= 0) lo = 0;
  return [lo, hi];
}
