// The scrolling window of recent samples, column by column, that the live plots and the trail draw from.

/**
 * Recent values of the chosen columns, oldest first, at most `capacity` samples.
 * Storage is twice the capacity so that appending is O(1) and the window stays contiguous:
 * when the storage is full, its newer half is moved to the front.
 */
export class SampleWindow {
  constructor(columns, capacity) {
    this.columns = columns;
    this.capacity = capacity;
    this.data = Object.fromEntries(columns.map((c) => [c, new Array(2 * capacity)]));
    this.start = 0;
    this.end = 0;
    this.version = 0;   // bumps on every change, so a renderer knows whether to redraw
  }

  get length() { return this.end - this.start; }

  clear() {
    this.start = 0;
    this.end = 0;
    this.version++;
  }

  /** Put older samples (oldest first) in front of the ones held, e.g. the recent past read from the log. */
  prepend(older) {
    const held = Array.from({ length: this.length }, (_, i) =>
      Object.fromEntries(this.columns.map((c) => [c, this.data[c][this.start + i]])));
    this.clear();
    for (const s of older.slice(-this.capacity)) this.push(s);
    for (const s of held) this.push(s);
  }

  /** Append one sample (an object with flight-log field names); blanks are stored as null. */
  push(sample) {
    if (this.end === 2 * this.capacity) {
      for (const c of this.columns) this.data[c].copyWithin(0, this.capacity, this.end);
      this.start = Math.max(0, this.start - this.capacity);
      this.end = this.capacity;
    }
    for (const c of this.columns) {
      const v = sample[c];
      this.data[c][this.end] = typeof v === "number" && Number.isFinite(v) ? v : null;
    }
    this.end++;
    if (this.end - this.start > this.capacity) this.start++;
    this.version++;
  }

  /** Index of the first sample whose `column` is >= value (the column must be increasing, like t_s). */
  lowerBound(column, value) {
    const arr = this.data[column];
    let lo = this.start, hi = this.end;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (arr[mid] < value) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  /** Copies of `columns` for the samples whose t_s is within `seconds` of the newest one. */
  tail(columns, seconds, timeColumn = "t_s") {
    if (!this.length) return columns.map(() => []);
    const newest = this.data[timeColumn][this.end - 1];
    const from = this.lowerBound(timeColumn, newest - seconds);
    return columns.map((c) => this.data[c].slice(from, this.end));
  }

  /** The last value of `column`, or null. */
  last(column) {
    return this.length ? this.data[column][this.end - 1] : null;
  }
}
