// What the viewer's end-to-end tests (e2e.mjs, e2e-chain.mjs) share: Debian's Chromium with
// its flags, and the named checks with their tally.

export const CHROMIUM = "/usr/bin/chromium";
export const ARGS = [
  "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
  "--disable-component-update", "--no-first-run", "--disable-sync", "--disable-quic",
];

/** How many checks passed and failed so far. */
export const tally = { passed: 0, failed: 0 };

/** Runs one named check: a thrown error fails it; a returned string is its note. */
export async function check(name, fn) {
  try {
    const note = await fn();
    tally.passed++;
    console.log(`ok   ${name}${note ? ` (${note})` : ""}`);
  } catch (err) {
    tally.failed++;
    console.log(`FAIL ${name}: ${err && err.message ? err.message : err}`);
  }
}

export function assert(cond, msg) { if (!cond) throw new Error(msg); }
