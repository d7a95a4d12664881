// Where each field of a JSON text is, by the paths the server's errors name:
// "constraints[0].metric", "design_variables[2]", "system.mounts[1].k0[2]".
// A small recursive-descent scan of the text itself (JSON.parse keeps no positions).

// Map of path -> {from, to}: an object member's key (quotes included), or a list item's
// value (its first character for an object or a list). Throws on text that is no JSON.
export function fieldOffsets(text) {
  const found = new Map();
  let i = 0;
  const fail = () => { throw new SyntaxError(`not JSON at offset ${i}`); };
  const space = () => { while (i < text.length && " \t\n\r".includes(text[i])) i++; };
  const string = () => {
    if (text[i] !== '"') fail();
    const start = i++;
    while (i < text.length && text[i] !== '"') i += text[i] === "\\" ? 2 : 1;
    if (i >= text.length) fail();
    i++;
    return JSON.parse(text.slice(start, i));
  };
  const value = (path) => {
    space();
    const start = i;
    if (text[i] === "{") {
      i++;
      space();
      if (text[i] === "}") { i++; return start; }
      for (;;) {
        space();
        const keyStart = i;
        const key = string();
        const member = path ? `${path}.${key}` : key;
        found.set(member, { from: keyStart, to: i });
        space();
        if (text[i++] !== ":") fail();
        value(member);
        space();
        if (text[i] === ",") { i++; continue; }
        if (text[i++] !== "}") fail();
        return start;
      }
    }
    if (text[i] === "[") {
      i++;
      space();
      if (text[i] === "]") { i++; return start; }
      for (let n = 0; ; n++) {
        const item = `${path}[${n}]`;
        space();
        const itemStart = i;
        const composite = text[i] === "{" || text[i] === "[";
        value(item);
        found.set(item, { from: itemStart, to: composite ? itemStart + 1 : i });
        space();
        if (text[i] === ",") { i++; continue; }
        if (text[i++] !== "]") fail();
        return start;
      }
    }
    if (text[i] === '"') { string(); return start; }
    const scalar = /^(?:-?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?|true|false|null)/.exec(text.slice(i, i + 400));
    if (!scalar) fail();
    i += scalar[0].length;
    return start;
  };
  value("");
  return found;
}

// The place of the deepest field of ``path`` that the text has: an error about a field the
// text lacks ("field required") points at its parent.
export function fieldOffset(text, path) {
  const found = fieldOffsets(text);
  for (let p = path; p; p = p.replace(/(\.[^.[\]]*|\[\d+\])$/, "")) {
    if (found.has(p)) return found.get(p);
    if (!/(\.[^.[\]]*|\[\d+\])$/.test(p)) break;
  }
  return null;
}
