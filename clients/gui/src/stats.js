// Order statistics of a list of durations (ms), for the page's frame and Watch timings.
export function percentiles(values) {
  const s = [...values].sort((a, b) => a - b);
  const at = (q) => (s.length ? s[Math.min(s.length - 1, Math.floor(q * s.length))] : NaN);
  return {count: s.length, median_ms: at(0.5), p95_ms: at(0.95), p99_ms: at(0.99),
          max_ms: s.length ? s[s.length - 1] : NaN};
}
