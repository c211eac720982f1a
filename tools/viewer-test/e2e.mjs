// End-to-end test of a generated viewer page in Debian's Chromium, driven by
// playwright-core (no downloaded browser).
//
//   node e2e.mjs PAGE.html [--big] [--gait] [--arm] [--screenshot FILE [--at SECONDS]]
//
// --big additionally requires the page to hold a large plan (>= 20,000
// samples, e.g. make_plan.py --duration 20 --rate 1000), so the frame-time
// check really measures the worst case. --gait requires a handplan.plan/2
// gait (re-place phases, grasp.quality; make_plan.py --gait), so its checks
// cannot be skipped unseen. Prints "viewer-e2e: N passed, M failed" last and
// exits non-zero on any failure.

import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { execFileSync } from "node:child_process";
import { fileURLToPath, pathToFileURL } from "node:url";
import { ARGS, CHROMIUM, assert, check, tally } from "./harness.mjs";


function parseArgs(argv) {
  const out = { page: null, big: false, gait: false, arm: false, screenshot: null, at: null };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (a === "--big") out.big = true;
    else if (a === "--gait") out.gait = true;
    else if (a === "--arm") out.arm = true;
    else if (a === "--screenshot") out.screenshot = argv[++i];
    else if (a === "--at") out.at = Number(argv[++i]);
    else if (!out.page && !a.startsWith("--")) out.page = a;
    else throw new Error(`unknown argument ${a}`);
  }
  if (!out.page) throw new Error("usage: node e2e.mjs PAGE.html [--big] [--gait] [--arm] [--screenshot FILE [--at SECONDS]]");
  return out;
}

/** Open a page and record console errors and uncaught page errors. */
async function openPage(context, file) {
  const page = await context.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(`console: ${m.text()}`); });
  page.on("pageerror", (e) => errors.push(`pageerror: ${e.message}`));
  await page.goto(pathToFileURL(path.resolve(file)).href, { waitUntil: "load", timeout: 120000 });
  return { page, errors };
}

/** Pixel statistics of the scene canvas: non-background count and a hash. */
async function canvasStats(page) {
  return page.evaluate(() => {
    const c = document.getElementById("scene");
    const ctx = c.getContext("2d");
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    const bg = [d[0], d[1], d[2]];
    let nonBg = 0;
    const colors = new Set();
    for (let i = 0; i < d.length; i += 4) {
      if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 12) nonBg++;
      if ((i & 63) === 0) colors.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    }
    return { w: c.width, h: c.height, nonBg, colors: colors.size };
  });
}

/** Number of scene pixels that differ between two getImageData snapshots. */
async function snapshot(page) {
  return page.evaluate(() => {
    const c = document.getElementById("scene");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    // Keep the snapshot in the page (a big array over the wire is slow).
    window.__snaps = window.__snaps || [];
    window.__snaps.push(d);
    return window.__snaps.length - 1;
  });
}
async function pixelDiff(page, a, b) {
  return page.evaluate(([a, b]) => {
    const x = window.__snaps[a];
    const y = window.__snaps[b];
    if (x.length !== y.length) return Infinity;
    let n = 0;
    for (let i = 0; i < x.length; i += 4) {
      if (Math.abs(x[i] - y[i]) + Math.abs(x[i + 1] - y[i + 1]) + Math.abs(x[i + 2] - y[i + 2]) > 30) n++;
    }
    return n;
  }, [a, b]);
}

/** Scene pixels within `tol` (sum of channel differences) of an #rrggbb colour. */
async function colorPixels(page, hex, tol = 40) {
  return page.evaluate(([hex, tol]) => {
    const n = parseInt(hex.slice(1), 16);
    const [r, g, b] = [(n >> 16) & 255, (n >> 8) & 255, n & 255];
    const c = document.getElementById("scene");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let count = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (Math.abs(d[i] - r) + Math.abs(d[i + 1] - g) + Math.abs(d[i + 2] - b) < tol) count++;
    }
    return count;
  }, [hex, tol]);
}

/** What #phase-label should say for a plan phase (the viewer's phaseTitle). */
function expectedLabel(p) {
  return p.kind === "replace" && typeof p.finger === "string" ? `${p.name} (${p.finger} lifted)` : p.name;
}

/** The plan JSON embedded in a page (the escaped form is still JSON). */
function pagePlan(srcHtml) {
  const m = /<script type="application\/json" id="plan-data">([\s\S]*?)<\/script>/.exec(srcHtml);
  assert(m, "page has no plan-data script element");
  return JSON.parse(m[1]);
}

/** Build a page from a plan object with make_page.py, as run.sh does. */
function makePage(plan, dir, name) {
  const here = path.dirname(fileURLToPath(import.meta.url));
  const json = path.join(dir, `${name}.json`);
  const html = path.join(dir, `${name}.html`);
  fs.writeFileSync(json, JSON.stringify(plan));
  execFileSync("python3", [path.join(here, "make_page.py"), json, html]);
  return html;
}

/** Write a copy of the page with the plan JSON replaced by `json`. */
function variantPage(srcHtml, json, dir, name) {
  const re = /(<script type="application\/json" id="plan-data">)([\s\S]*?)(<\/script>)/;
  assert(re.test(srcHtml), "page has no plan-data script element");
  const file = path.join(dir, name);
  fs.writeFileSync(file, srcHtml.replace(re, (_, a, _b, c) => a + json + c));
  return file;
}

async function main() {
  const opts = parseArgs(process.argv.slice(2));
  assert(fs.existsSync(CHROMIUM), `${CHROMIUM} is missing: apt-get install -y chromium`);
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "viewer-e2e-"));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    headless: true,
    args: ARGS,
    viewport: { width: 1280, height: 900 },
    deviceScaleFactor: 1,
  });
  try {
    const { page, errors } = await openPage(context, opts.page);
    await page.waitForFunction(() => window.handplanViewer && "ready" in window.handplanViewer, null, { timeout: 120000 });

    const info = await page.evaluate(() => {
      const plan = JSON.parse(document.getElementById("plan-data").textContent);
      return {
        ready: window.handplanViewer.ready,
        startupMs: window.handplanViewer.startupMs,
        error: window.handplanViewer.error || null,
        n: plan.samples.length,
        t0: plan.samples[0].t,
        t1: plan.samples[plan.samples.length - 1].t,
        phases: plan.phases,
        quality: (plan.grasp && plan.grasp.quality) || null,
        pairs: (plan.checks && plan.checks.pairs) || [],
        unsettled: plan.unsettled || [],
        hasPhysics: !!(plan.checks && plan.checks.physics),
      };
    });

    await check("viewer starts (handplanViewer.ready, no error message)", async () => {
      assert(info.ready === true, `not ready: ${info.error}`);
      assert(await page.locator("#message").isHidden(), "error message is shown");
      return `${info.n} samples, ${info.t1 - info.t0} s, ready after ${Math.round(info.startupMs)} ms`;
    });

    await check("scene canvas is not blank", async () => {
      await page.evaluate(() => window.handplanViewer.seek(0));
      const s = await canvasStats(page);
      assert(s.w > 100 && s.h > 100, `canvas is ${s.w}x${s.h}`);
      assert(s.nonBg > 0.02 * s.w * s.h, `only ${s.nonBg} drawn pixels`);
      assert(s.colors > 20, `only ${s.colors} colours`);
      const png = await page.locator("#scene").screenshot();
      assert(png.length > 5000, `screenshot is only ${png.length} bytes`);
      return `${s.nonBg} drawn pixels, ${s.colors} colours`;
    });

    await check("t=0 differs from the end of the grasp phase", async () => {
      const grasp = info.phases.find((p) => p.name === "grasp");
      assert(grasp, "plan has no grasp phase");
      await page.evaluate(() => window.handplanViewer.seek(0));
      const shotA = await page.locator("#scene").screenshot();
      const a = await snapshot(page);
      await page.evaluate((t) => window.handplanViewer.seek(t), grasp.end_s - 1e-6);
      const shotB = await page.locator("#scene").screenshot();
      const b = await snapshot(page);
      assert(!shotA.equals(shotB), "screenshots are identical");
      const diff = await pixelDiff(page, a, b);
      assert(diff > 500, `only ${diff} pixels changed`);
      return `${diff} pixels changed`;
    });

    await check("moving the time slider changes #phase-label", async () => {
      const setSlider = (t) => page.evaluate((t) => {
        const s = document.getElementById("time-slider");
        s.value = String(t);
        s.dispatchEvent(new Event("input", { bubbles: true }));
        return document.getElementById("phase-label").textContent;
      }, t);
      const mid = (p) => (p.start_s + p.end_s) / 2;
      const labels = [];
      for (const p of info.phases) {
        const label = await setSlider(mid(p));
        assert(label === expectedLabel(p), `at t=${mid(p)} label is "${label}", expected "${expectedLabel(p)}"`);
        const viaApi = await page.evaluate((t) => window.handplanViewer.phaseAt(t), mid(p));
        assert(viaApi === p.name, `phaseAt(${mid(p)}) = "${viaApi}"`);
        labels.push(label);
      }
      assert(new Set(labels).size >= 2, `label never changed: ${labels}`);
      const timeText = await page.locator("#time-label").textContent();
      assert(/\d\.\d{3} s/.test(timeText), `time label "${timeText}"`);
      return labels.length > 6 ? `${labels.length} phases: ${labels.slice(0, 5).join(" -> ")} -> ...` : labels.join(" -> ");
    });

    await check("play advances time, pause stops it", async () => {
      await page.evaluate(() => window.handplanViewer.seek(0));
      await page.click("#play");
      await page.waitForTimeout(600);
      await page.click("#play");
      const t1 = await page.evaluate(() => window.handplanViewer.time());
      await page.waitForTimeout(200);
      const t2 = await page.evaluate(() => window.handplanViewer.time());
      assert(t1 > 0.1, `time only reached ${t1}`);
      assert(t1 === t2, `time moved after pause: ${t1} -> ${t2}`);
      return `t=${t1.toFixed(3)} s after 0.6 s`;
    });

    await check("view buttons and mouse orbit/zoom change the scene", async () => {
      await page.evaluate((t) => window.handplanViewer.seek(t), info.t1 * 0.4);
      const base = await snapshot(page);
      const diffs = [];
      for (const id of ["view-front", "view-side", "view-top"]) {
        await page.click(`#${id}`);
        await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
        diffs.push(await pixelDiff(page, base, await snapshot(page)));
      }
      await page.click("#view-reset");
      const box = await page.locator("#scene").boundingBox();
      await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
      await page.mouse.down();
      await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 40, { steps: 5 });
      await page.mouse.up();
      await page.mouse.wheel(0, -300);
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      diffs.push(await pixelDiff(page, base, await snapshot(page)));
      await page.click("#view-reset");
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      const back = await pixelDiff(page, base, await snapshot(page));
      assert(diffs.every((d) => d > 500), `some view did not change the scene: ${diffs}`);
      assert(back === 0, `reset view does not restore the default view (${back} px differ)`);
      return `changed px: ${diffs.join(", ")}`;
    });

    await check("clicking the chart seeks", async () => {
      const box = await page.locator("#chart").boundingBox();
      await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
      const t = await page.evaluate(() => window.handplanViewer.time());
      const mid = (info.t0 + info.t1) / 2;
      const tol = 0.08 * (info.t1 - info.t0);
      assert(Math.abs(t - mid) < tol, `clicked the middle, got t=${t}`);
      const slider = await page.evaluate(() => Number(document.getElementById("time-slider").value));
      assert(Math.abs(slider - t) < 1e-6, `slider ${slider} does not follow ${t}`);
      return `t=${t.toFixed(3)} s`;
    });

    if (info.pairs.length > 0 && typeof info.pairs[0].t === "number") {
      await check("closest pair is highlighted at its time", async () => {
        const p = info.pairs[0];
        await page.evaluate((t) => window.handplanViewer.seek(t), p.t);
        const active = await page.evaluate(() => window.handplanViewer.activeChecks());
        assert(active.some((a) => a.includes(p.a) && a.includes(p.b)), `active: ${active}`);
        const listed = await page.locator("#checks .event.active").count();
        assert(listed >= 1, "no check entry is marked active");
        if (info.hasPhysics) {
          const v = await page.locator("#physics-verdict").textContent();
          assert(v.startsWith("physics:"), `verdict line "${v}"`);
        }
        return active.join(", ");
      });
    }

    if (info.unsettled.length > 0) {
      await check("the planner's warnings that the ball is not held still are listed", async () => {
        const listed = await page.locator("#checks .event.unsettled").count();
        assert(listed === info.unsettled.length, `${listed} listed of ${info.unsettled.length}`);
        const u = info.unsettled[0];
        await page.evaluate((t) => window.handplanViewer.seek(t), u.t);
        const active = await page.evaluate(() => window.handplanViewer.activeChecks());
        assert(active.some((a) => a.startsWith("unsettled:")), `active: ${active}`);
        return `${listed} warnings`;
      });
    }

    if (opts.arm) {
      await check("--arm: the world view draws the arm and the table; the button switches to the palm frame and back", async () => {
        const button = page.locator("#view-frame");
        assert(await button.isVisible(), "no frame button");
        const carry = info.phases.find((p) => p.name === "carry");
        assert(carry, "no carry phase");
        const mid = (carry.start_s + carry.end_s) / 2;
        // A click asks for a redraw on the next frame; seeking draws at once.
        const redraw = () => page.evaluate((t) => window.handplanViewer.seek(t), mid);
        await redraw();
        await page.click("#view-reset");
        await redraw();
        const armGrey = "#8d939c";
        const inWorld = await colorPixels(page, armGrey, 30);
        assert((await button.textContent()).includes("palm frame"), `button: ${await button.textContent()}`);
        await button.click();
        await redraw();
        const inPalm = await colorPixels(page, armGrey, 30);
        assert((await button.textContent()).includes("world"), `button: ${await button.textContent()}`);
        assert(inWorld > 2000 && inPalm < inWorld / 5, `arm pixels: world ${inWorld}, palm ${inPalm}`);
        await button.click();
        await redraw();
        const again = await colorPixels(page, armGrey, 30);
        assert(Math.abs(again - inWorld) < 0.05 * inWorld, `back to the world view: ${again} vs ${inWorld}`);
        return `arm pixels: world view ${inWorld}, palm frame ${inPalm}`;
      });
    }

    const replace = info.phases.find((p) => p.kind === "replace" && typeof p.finger === "string");
    if (opts.gait) {
      await check("--gait: the plan has re-place phases and a grasp.quality", async () => {
        assert(replace, "no replace phase with a finger");
        assert(info.quality, "no grasp.quality");
        return `${info.phases.length} phases`;
      });
    }
    if (replace) {
      await check("a re-place phase names the lifted finger and marks it in the scene", async () => {
        // The index finger's re-placement if there is one: it is seen from the
        // default view (the thumb's is partly behind the ball).
        const p = info.phases.find((q) => q.kind === "replace" && q.finger === "index") || replace;
        const i = info.phases.indexOf(p);
        const op = info.phases.slice(i).find((q) => q.kind === "operate") || info.phases.find((q) => q.kind === "operate");
        assert(op, "no operate phase to compare with");
        await page.click("#view-reset");
        const at = async (q) => {
          await page.evaluate((t) => window.handplanViewer.seek(t), (q.start_s + q.end_s) / 2);
          return {
            label: await page.locator("#phase-label").textContent(),
            marks: await page.evaluate(() => window.handplanViewer.sceneMarks()),
            lifted: await colorPixels(page, "#8e24aa"),
            snap: await snapshot(page),
          };
        };
        const r = await at(p);
        const o = await at(op);
        assert(r.label === `${p.name} (${p.finger} lifted)`, `label "${r.label}"`);
        assert(r.marks.lifted === p.finger, `sceneMarks().lifted = ${r.marks.lifted}`);
        if (Array.isArray(p.holding)) {
          assert(!r.marks.holding.includes(p.finger), `the lifted finger holds: ${r.marks.holding}`);
          assert(r.marks.holding.length >= 1, "no finger holds in the re-placement");
        }
        assert(o.label === op.name && o.marks.lifted === null, `at ${op.name}: "${o.label}", lifted ${o.marks.lifted}`);
        assert(r.lifted > 150, `only ${r.lifted} px in the lifted colour during ${p.name}`);
        assert(o.lifted < 0.05 * r.lifted, `${o.lifted} px in the lifted colour during ${op.name}`);
        const diff = await pixelDiff(page, r.snap, o.snap);
        assert(diff > 500, `only ${diff} px differ between ${p.name} and ${op.name}`);
        return `${p.name}: ${r.lifted} lifted-colour px, holding ${r.marks.holding.join(", ")}; ${op.name}: ${o.lifted} px`;
      });

      await check("the panel shows the current phase's note", async () => {
        const withNote = info.phases.find((q) => typeof q.note === "string" && q.note);
        const without = info.phases.find((q) => !q.note);
        assert(withNote, "no phase has a note");
        await page.evaluate((t) => window.handplanViewer.seek(t), (withNote.start_s + withNote.end_s) / 2);
        const note = page.locator("#phase-note");
        assert(await note.isVisible(), "#phase-note is hidden");
        assert((await note.textContent()) === withNote.note, `note "${await note.textContent()}"`);
        if (without) {
          await page.evaluate((t) => window.handplanViewer.seek(t), (without.start_s + without.end_s) / 2);
          assert(await note.isHidden(), `#phase-note shown in ${without.name}`);
        }
        return withNote.note.slice(0, 50);
      });

      await check("chart phase labels fit their bands at two widths", async () => {
        const notes = [];
        for (const width of [1280, 760]) {
          await page.setViewportSize({ width, height: 900 });
          await page.waitForTimeout(200);
          const labels = await page.evaluate(() => window.handplanViewer.chartLabels());
          assert(labels.length >= 2, `only ${labels.length} labels at ${width} px`);
          for (const l of labels) assert(l.left >= l.x0 && l.right <= l.x1, `"${l.text}" overflows its band`);
          for (let k = 1; k < labels.length; k++) {
            assert(labels[k].left >= labels[k - 1].right, `"${labels[k - 1].text}" overlaps "${labels[k].text}"`);
          }
          notes.push(`${width} px: ${labels.length} labels`);
        }
        await page.setViewportSize({ width: 1280, height: 900 });
        await page.waitForTimeout(200);
        return notes.join(", ");
      });
    }

    if (info.quality) {
      await check("the quality panel shows the holding margin", async () => {
        const q = info.quality;
        const cell = page.locator("#quality-holding td");
        const text = await cell.textContent();
        const cls = await cell.getAttribute("class");
        assert(/\u00d7 weight/.test(text), `holding margin "${text}"`);
        assert(Math.abs(parseFloat(text) - q.holding_alpha) < 0.01 * Math.abs(q.holding_alpha) + 1e-9, `"${text}" vs ${q.holding_alpha}`);
        assert(cls === (q.holding_alpha >= 1 ? "good" : "bad"), `class "${cls}" for alpha ${q.holding_alpha}`);
        const closure = await page.locator("#quality-closure td").textContent();
        assert(closure === (q.force_closure ? "yes" : "no"), `force closure "${closure}"`);
        const rows = await page.locator("#quality tr").count();
        return `${text}, ${rows} rows`;
      });
    }

    await check(`median frame time over 60 seeks < 16 ms${opts.big ? " (big plan)" : ""}`, async () => {
      if (opts.big) assert(info.n >= 20000, `--big needs >= 20000 samples, page has ${info.n}`);
      const times = await page.evaluate(([t0, t1]) => {
        const out = [];
        for (let k = 0; k < 60; k++) {
          // Spread the seeks along the plan, jumping back and forth.
          const f = ((k * 37) % 60) / 59;
          window.handplanViewer.seek(t0 + f * (t1 - t0));
          out.push(window.handplanViewer.frameTimeMs());
        }
        return out;
      }, [info.t0, info.t1]);
      const sorted = [...times].sort((a, b) => a - b);
      const median = sorted[Math.floor(sorted.length / 2)];
      assert(median < 16, `median ${median.toFixed(2)} ms`);
      return `median ${median.toFixed(2)} ms, max ${sorted[sorted.length - 1].toFixed(2)} ms`;
    });

    await check("resizing the window re-lays out the canvases", async () => {
      const before = await page.evaluate(() => [document.getElementById("scene").width, document.getElementById("chart").width]);
      await page.setViewportSize({ width: 1000, height: 800 });
      await page.waitForTimeout(200);
      const after = await page.evaluate(() => [document.getElementById("scene").width, document.getElementById("chart").width]);
      await page.setViewportSize({ width: 1280, height: 900 });
      await page.waitForTimeout(200);
      assert(after[0] < before[0] && after[1] < before[1], `canvas widths ${before} -> ${after}`);
      const s = await canvasStats(page);
      assert(s.nonBg > 0.02 * s.w * s.h, "scene blank after resize");
      return `scene ${before[0]} -> ${after[0]} px wide`;
    });

    if (opts.screenshot) {
      const grasp = info.phases.find((p) => p.name === "grasp");
      await page.click("#view-reset");
      const at = Number.isFinite(opts.at) ? opts.at : grasp ? grasp.end_s - 1e-6 : info.t1 / 2;
      await page.evaluate((t) => window.handplanViewer.seek(t), at);
      await page.screenshot({ path: opts.screenshot });
      console.log(`screenshot written to ${opts.screenshot}`);
    }

    await check("no console errors or page errors", async () => {
      assert(errors.length === 0, errors.join("; "));
    });
    await page.close();

    // Broken pages must explain themselves in the page, with a clean console.
    const html = fs.readFileSync(opts.page, "utf8");
    const dir = fs.mkdtempSync(path.join(os.tmpdir(), "viewer-e2e-pages-"));
    const cases = [
      ["malformed JSON shows a message", variantPage(html, '{"format": "handplan.plan/1", broken', dir, "bad.html"), /malformed/i],
      ["missing plan data shows a message", variantPage(html, "/*HANDPLAN_" + "PLAN_JSON*/", dir, "none.html"), /no plan data/i],
      ["invalid plan shows a message", variantPage(html, '{"format":"handplan.plan/1","hand":{"fingers":[]},"samples":[]}', dir, "invalid.html"), /cannot be shown/i],
    ];
    if (info.quality) {
      await check("a holding margin below 1 shows red", async () => {
        const plan = pagePlan(html);
        plan.grasp.quality.holding_alpha = 0.62;
        const { page: p, errors: errs } = await openPage(context, makePage(plan, dir, "weak"));
        await p.waitForFunction(() => window.handplanViewer && window.handplanViewer.ready, null, { timeout: 60000 });
        const cell = p.locator("#quality-holding td");
        const text = await cell.textContent();
        const color = await cell.evaluate((e) => getComputedStyle(e).color);
        const cls = await cell.getAttribute("class");
        await p.close();
        assert(cls === "bad" && /does not hold/.test(text), `"${text}" class "${cls}"`);
        assert(color === "rgb(198, 40, 40)", `colour ${color}`);
        assert(errs.length === 0, errs.join("; "));
        return `${text} in ${color}`;
      });
    }
    await check("a hand named </script><!--<script>x displays (make_page.py escapes <)", async () => {
      const hostile = "</script><!--<script>x";
      const plan = pagePlan(html);
      plan.hand.name = hostile;
      const file = makePage(plan, dir, "hostile");
      const data = /id="plan-data">([\s\S]*?)<\/script>/.exec(fs.readFileSync(file, "utf8"))[1];
      assert(!data.includes("<"), "the embedded JSON still has a <");
      const { page: p, errors: errs } = await openPage(context, file);
      await p.waitForFunction(() => window.handplanViewer && "ready" in window.handplanViewer, null, { timeout: 60000 });
      const ready = await p.evaluate(() => window.handplanViewer.ready);
      const title = await p.locator("#plan-title").textContent();
      const scripts = await p.evaluate(() => document.scripts.length);
      await p.close();
      assert(ready === true, "viewer not ready");
      assert(title.startsWith(hostile), `title "${title}"`);
      assert(scripts === 2, `${scripts} script elements (expected the data and the viewer)`);
      assert(errs.length === 0, errs.join("; "));
      return title;
    });
    for (const [name, file, re] of cases) {
      await check(name, async () => {
        const { page: p, errors: errs } = await openPage(context, file);
        await p.waitForFunction(() => window.handplanViewer && "ready" in window.handplanViewer, null, { timeout: 30000 });
        const visible = await p.locator("#message").isVisible();
        const text = (await p.locator("#message").textContent()) || "";
        await p.close();
        assert(visible, "message is not visible");
        assert(re.test(text), `message "${text}"`);
        assert(errs.length === 0, errs.join("; "));
        return text.split("\n")[0].slice(0, 70);
      });
    }
    fs.rmSync(dir, { recursive: true, force: true });
  } finally {
    await context.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
}

main()
  .catch((err) => {
    tally.failed++;
    console.log(`FAIL e2e run: ${err && err.stack ? err.stack : err}`);
  })
  .finally(() => {
    console.log(`viewer-e2e: ${tally.passed} passed, ${tally.failed} failed`);
    process.exitCode = tally.failed === 0 ? 0 : 1;
  });
