// The designs of a comparison in the address: compare.html?study=7&designs=k3,k5,g2i4 names
// final Pareto design 3, Pareto design 5 and design 4 of stored generation 2 (the design
// page's k= and gen=&i=). At most MAX_COMPARED designs, each once.
export const MAX_COMPARED = 8;

export const refToken = (ref) => (ref.k !== undefined ? `k${ref.k}` : `g${ref.gen}i${ref.i}`);

// "k3" -> {k: 3}, "g2i4" -> {gen: 2, i: 4}; anything else null (generations count from 1).
export function parseToken(token) {
  const pareto = /^k(\d+)$/.exec(token);
  if (pareto) return { k: Number(pareto[1]) };
  const stored = /^g(\d+)i(\d+)$/.exec(token);
  if (stored && Number(stored[1]) >= 1) return { gen: Number(stored[1]), i: Number(stored[2]) };
  return null;
}

// The address's list: {refs} in its order without repeats, or {error} naming the bad entry.
export function parseDesigns(text) {
  const tokens = (text ?? "").split(",").map((t) => t.trim()).filter(Boolean);
  if (!tokens.length) return { error: "No designs in the address (designs=k3,k5,g2i4): pick them on the study's page." };
  const refs = [], seen = new Set();
  for (const token of tokens) {
    const ref = parseToken(token);
    if (!ref) return { error: `"${token}" names no design: write k<Pareto design> or g<generation>i<design>, e.g. k3 or g2i4.` };
    if (!seen.has(token)) refs.push(ref);
    seen.add(token);
  }
  if (refs.length > MAX_COMPARED) return { error: `${refs.length} designs named: a comparison holds at most ${MAX_COMPARED}.` };
  return { refs };
}

export const compareUrl = (studyId, refs) => `/compare.html?study=${studyId}&designs=${refs.map(refToken).join(",")}`;
export const designUrl = (studyId, ref) => `/design.html?study=${studyId}&${ref.k !== undefined ? `k=${ref.k}` : `gen=${ref.gen}&i=${ref.i}`}`;
