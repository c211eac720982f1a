// End-to-end test of a chain plan's viewer page (`handplan view` of a `handplan grasp` plan) in
// Debian's Chromium, driven by playwright-core.
//
//   node e2e-chain.mjs PAGE.html [--turn] [--screenshot FILE [--at SECONDS]]
//
// --turn requires the plan to turn the ball (a `turn` phase), so that check cannot be skipped
// unseen. Prints "viewer-e2e-chain: N passed, M failed" last and exits non-zero on a failure.

import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { pathToFileURL } from "node:url";
import { ARGS, CHROMIUM, assert, check, tally } from "./harness.mjs";


const argv = process.argv.slice(2);
const opts = { page: null, turn: false, screenshot: null, at: null };
for (let i = 0; i < argv.length; i++) {
  if (argv[i] === "--turn") opts.turn = true;
  else if (argv[i] === "--screenshot") opts.screenshot = argv[++i];
  else if (argv[i] === "--at") opts.at = Number(argv[++i]);
  else if (!opts.page) opts.page = argv[i];
  else throw new Error(`unknown argument ${argv[i]}`);
}
if (!opts.page) throw new Error("usage: node e2e-chain.mjs PAGE.html [--turn] [--screenshot FILE [--at SECONDS]]");


/** Scene pixels that differ from the background, and a snapshot kept in the page. */
async function snapshot(page) {
  return page.evaluate(() => {
    const c = document.getElementById("scene");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let drawn = 0;
    for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - d[0]) + Math.abs(d[i + 1] - d[1]) + Math.abs(d[i + 2] - d[2]) > 12) drawn++;
    window.__snaps = window.__snaps || [];
    window.__snaps.push(d);
    return { id: window.__snaps.length - 1, drawn, size: c.width * c.height };
  });
}
async function pixelDiff(page, a, b) {
  return page.evaluate(([a, b]) => {
    const x = window.__snaps[a];
    const y = window.__snaps[b];
    let n = 0;
    for (let i = 0; i < x.length; i += 4) if (Math.abs(x[i] - y[i]) + Math.abs(x[i + 1] - y[i + 1]) + Math.abs(x[i + 2] - y[i + 2]) > 30) n++;
    return n;
  }, [a, b]);
}

const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "viewer-e2e-chain-"));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: CHROMIUM, headless: true, args: ARGS, viewport: { width: 1280, height: 900 }, deviceScaleFactor: 1,
});
try {
  const page = await context.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(`console: ${m.text()}`); });
  page.on("pageerror", (e) => errors.push(`pageerror: ${e.message}`));
  await page.goto(pathToFileURL(path.resolve(opts.page)).href, { waitUntil: "load", timeout: 120000 });
  await page.waitForFunction(() => window.handplanViewer && "ready" in window.handplanViewer, null, { timeout: 120000 });
  const info = await page.evaluate(() => {
    const data = JSON.parse(document.getElementById("plan-data").textContent);
    return {
      ready: window.handplanViewer.ready, kind: window.handplanViewer.kind, error: window.handplanViewer.error || null,
      format: data.format, phases: data.phases, fingers: data.fingers.map((f) => f.name),
      parts: data.parts.length, t0: data.samples[0].t, t1: data.samples[data.samples.length - 1].t,
      clean: data.checks ? data.checks.clean : null,
    };
  });

  await check("the chain viewer starts (ready, no error message)", async () => {
    assert(info.format === "handplan.chain-view/1", `format ${info.format}`);
    assert(info.ready === true && info.kind === "chain", `not ready: ${info.error}`);
    assert(await page.locator("#message").isHidden(), "the error message is shown");
    return `${info.fingers.length} fingers, ${info.parts} shapes, ${(info.t1 - info.t0).toFixed(2)} s`;
  });

  const grasp = info.phases.find((p) => p.name === "grasp");
  const hold = info.phases.find((p) => p.name === "hold");
  await check("every shape, semi-ball and the ball are drawn, and the scene is not blank", async () => {
    await page.evaluate((t) => window.handplanViewer.seek(t), hold.start_s + 0.01);
    const drawn = await page.evaluate(() => window.handplanViewer.drawn());
    const hulls = drawn.filter((d) => d.kind === "hull").length;
    const discs = drawn.filter((d) => d.kind === "disc").map((d) => d.name);
    assert(hulls === info.parts, `${hulls} of ${info.parts} shapes drawn`);
    for (const f of info.fingers) assert(discs.includes(`${f}.tip`), `no semi-ball of ${f}`);
    assert(drawn.some((d) => d.kind === "ball"), "no ball");
    const s = await snapshot(page);
    assert(s.drawn > 0.03 * s.size, `only ${s.drawn} pixels drawn`);
    return `${s.drawn} pixels`;
  });

  await check("the fingers move: the start and the grasp differ on screen", async () => {
    await page.evaluate((t) => window.handplanViewer.seek(t), info.t0);
    const a = await snapshot(page);
    await page.evaluate((t) => window.handplanViewer.seek(t), grasp.end_s - 0.01);
    const b = await snapshot(page);
    const diff = await pixelDiff(page, a.id, b.id);
    assert(diff > 500, `only ${diff} pixels changed`);
    return `${diff} pixels changed`;
  });

  await check("the phase label and panel follow the time", async () => {
    for (const p of info.phases) {
      await page.evaluate((t) => window.handplanViewer.seek(t), (p.start_s + p.end_s) / 2);
      const label = await page.locator("#phase-label").textContent();
      assert(label === p.name, `at ${p.name}: label ${label}`);
    }
    const kind = await page.locator("#phase-kind").textContent();
    assert(kind.startsWith(info.phases[info.phases.length - 1].name), kind);
    return info.phases.map((p) => p.name).join(", ");
  });

  await check("the check's verdict is shown", async () => {
    const text = await page.locator("#check-summary").textContent();
    assert(text.startsWith(info.clean ? "clean" : "NOT clean"), text);
    return text;
  });

  if (opts.turn) {
    await check("the ball turns during `turn` (its marks move) and the fingers roll", async () => {
      const turn = info.phases.find((p) => p.name === "turn");
      assert(turn, "the plan has no turn phase");
      await page.evaluate((t) => window.handplanViewer.seek(t), turn.start_s + 0.001);
      const a = await snapshot(page);
      await page.evaluate((t) => window.handplanViewer.seek(t), turn.end_s - 0.001);
      const b = await snapshot(page);
      const diff = await pixelDiff(page, a.id, b.id);
      assert(diff > 100, `only ${diff} pixels changed over the turn`);
      return `${diff} pixels changed`;
    });
  }

  await check("the time slider seeks and a frame draws in well under 100 ms", async () => {
    const box = await page.locator("#time-slider").boundingBox();
    await page.mouse.click(box.x + box.width * 0.75, box.y + box.height / 2);
    const t = await page.evaluate(() => window.handplanViewer.time());
    const expected = info.t0 + 0.75 * (info.t1 - info.t0);
    assert(Math.abs(t - expected) < 0.05 * (info.t1 - info.t0), `slider went to ${t}, not about ${expected}`);
    const ms = await page.evaluate(() => {
      const times = [];
      for (let k = 0; k < 20; k++) times.push(window.handplanViewer.seek(Math.random() * window.handplanViewer.duration()));
      times.sort((a, b) => a - b);
      return times[10];
    });
    assert(ms < 100, `median frame ${ms} ms`);
    return `median frame ${ms.toFixed(1)} ms`;
  });

  await check("orbiting the view changes the picture", async () => {
    const a = await snapshot(page);
    const box = await page.locator("#scene").boundingBox();
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 40, { steps: 4 });
    await page.mouse.up();
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => r())));
    const b = await snapshot(page);
    const diff = await pixelDiff(page, a.id, b.id);
    assert(diff > 500, `only ${diff} pixels changed`);
    return `${diff} pixels changed`;
  });

  if (opts.screenshot) {
    await page.evaluate((t) => window.handplanViewer.seek(t), Number.isFinite(opts.at) ? opts.at : hold.start_s);
    await page.evaluate(() => window.handplanViewer.setView("default"));
    await page.screenshot({ path: opts.screenshot });
  }

  await check("no console errors", async () => {
    assert(errors.length === 0, errors.join("; "));
  });
} finally {
  await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
console.log(`viewer-e2e-chain: ${tally.passed} passed, ${tally.failed} failed`);
process.exit(tally.failed ? 1 : 0);
