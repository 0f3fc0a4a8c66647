// Flight-log CSV (a header row of flight-log column names, then one row per sample) read in the browser.

/** Parse CSV text with a header row into {header, columns: {name: [numbers or null]}} (no quoted commas). */
export function parseCsv(text) {
  const lines = text.split(/\r?\n/).filter((l) => l.length);
  const header = (lines.shift() ?? "").split(",");
  const columns = Object.fromEntries(header.map((h) => [h, new Array(lines.length)]));
  lines.forEach((line, r) => {
    const cells = line.split(",");
    header.forEach((h, c) => {
      const v = cells[c];
      columns[h][r] = v === "" || v === undefined ? null : Number.isNaN(Number(v)) ? v : Number(v);
    });
  });
  return { header, columns };
}

/** The rows of a parsed CSV as sample objects, in order. */
export function rowsOf({ header, columns }) {
  const n = columns[header[0]]?.length ?? 0;
  return Array.from({ length: n }, (_, i) => Object.fromEntries(header.map((h) => [h, columns[h][i]])));
}
