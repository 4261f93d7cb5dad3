// h2r-console's figures in a real browser (Debian's chromium-headless-shell via puppeteer-core):
//  - stop promptness: Stop clicked on the page -> the page hears the simulator's EpisodeStatus
//    "paused" (click -> Interruption -> simulator pauses the arm -> status -> console -> page:
//    the arm is paused in the simulator before the page hears it, so this bounds it from above);
//  - display lag: observer frame published by the renderer (the CameraImage's DDS source stamp,
//    taken right after the frame is rendered and packed) -> drawn on the page's canvas, with each
//    frame's own stamp, at 640x480 and the renderer's 15 frames/s.
// Starts its own h2r-simulator (real time), h2r-renderer (observer camera) and h2r-console on a
// private DDS domain; no model services (no reminder is sent). Prints one JSON object.
//
//   node bench/console/console_bench.mjs [--stops 50] [--domain 200] [--bin build/bin]
// (run `PUPPETEER_SKIP_DOWNLOAD=1 npm ci` in tests/services/console/js first)
import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { launch, sleep, arg, CHROMIUM } from "../../tests/services/console/js/browser.mjs";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const bin = path.resolve(arg("--bin", path.join(root, "build/bin")));
const stops = Number(arg("--stops", "50"));
const domain = arg("--domain", "200");
const dir = fs.mkdtempSync(path.join(os.tmpdir(), "h2r-console-bench-"));

// Episodes without a mistake, long enough for many stops each.
const plan = { study_id: "bench", slots: [{ participant: "bench", episodes: [] }] };
for (let i = 1; i <= 12; ++i) {
  plan.slots[0].episodes.push({ episode_id: `bench-${i}`, scenario: i % 2 ? "kitchen" : "factory",
                                mistake: "none", seed: 100 + i, case_number: 0 });
}
fs.writeFileSync(path.join(dir, "plan.json"), JSON.stringify(plan));
fs.writeFileSync(path.join(dir, "sim.yaml"), "max_real_time_factor: 1\ninterruption_wait_s: 0.25\n");
fs.writeFileSync(path.join(dir, "renderer.yaml"), "observer: true\n");
const env = { ...process.env,
              CYCLONEDDS_URI: process.env.CYCLONEDDS_URI || `file://${root}/deploy/cyclonedds/loopback.xml` };
const children = [];
const start = (name, args) => {
  const log = fs.openSync(path.join(dir, name + ".log"), "w");
  const c = spawn(path.join(bin, name), ["--domain", domain, ...args], { env, stdio: ["ignore", log, log] });
  children.push(c);
  return c;
};
start("h2r-simulator", ["--config", path.join(dir, "sim.yaml")]);
start("h2r-renderer", ["--config", path.join(dir, "renderer.yaml")]);
start("h2r-console", ["--plan", path.join(dir, "plan.json"), "--listen", "127.0.0.1:0",
                      "--address-file", path.join(dir, "address.json")]);
const stopAll = () => children.forEach((c) => { try { c.kill("SIGTERM"); } catch (e) {} });
process.on("exit", stopAll);

let result;
try {
  let url = "";
  for (let i = 0; i < 200 && !url; ++i) {  // the console writes it once it listens
    try { url = JSON.parse(fs.readFileSync(path.join(dir, "address.json"))).url; } catch (e) { await sleep(100); }
  }
  await sleep(3000);  // discovery between the three
  const browser = await launch();
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 800 });
  await page.goto(url);
  await page.click("#join-btn");
  const state = () => page.evaluate(() => { const s = window.h2rState(); return s && s.episodes[s.current]; });
  const waitFor = async (f, ms) => { const end = Date.now() + ms;
    while (Date.now() < end) { const v = await f(); if (v) return v; await sleep(5); }
    throw new Error("timed out"); };
  await waitFor(state, 10000);
  let watchingMs = 0, framesWhileWatching = 0;
  while ((await page.evaluate(() => window.h2rStats.pauses.length)) < stops) {
    const e = await state();
    if (e.phase === "briefing") { await page.click("#start"); await sleep(50); continue; }
    if (e.phase === "outcome") {
      await page.click("label:has(#before2-3)"); await page.click("label:has(#after-3)");
      await page.click("#rate-after"); await sleep(200); continue;
    }
    if (e.phase !== "watching" || e.paused) { await sleep(10); continue; }
    // Watch for 0.4-0.8 s (frames must flow), then stop.
    const f0 = await page.evaluate(() => window.h2rStats.frames), t0 = Date.now();
    await sleep(400 + Math.random() * 400);
    framesWhileWatching += (await page.evaluate(() => window.h2rStats.frames)) - f0;
    watchingMs += Date.now() - t0;
    const now = await state();
    if (now.phase !== "watching" || now.paused) continue;
    const n = await page.evaluate(() => window.h2rStats.pauses.length);
    await page.click("#stop");
    await waitFor(async () => (await page.evaluate(() => window.h2rStats.pauses.length)) > n ||
                               (await state()).phase === "outcome", 5000);
    // The simulator waits 0.25 s for words, then the arm carries on and may be stopped again.
    await waitFor(async () => { const s = await state(); return (s.phase === "watching" && !s.paused) || s.phase === "outcome"; }, 5000);
  }
  const stats = await page.evaluate(() => window.h2rStats);
  const q = (v, p) => { const s = [...v].sort((a, b) => a - b); if (!s.length) return null;
    const i = (s.length - 1) * p / 100, lo = Math.floor(i), hi = Math.ceil(i);
    return +(s[lo] + (s[hi] - s[lo]) * (i - lo)).toFixed(2); };
  const lags = stats.lags.slice(20);  // past the first frames (decoder warm-up)
  result = {
    date: new Date().toISOString(), browser: CHROMIUM, cpus: os.cpus().length,
    stops: stats.pauses.length,
    stop_to_paused_ms: { p50: q(stats.pauses, 50), p90: q(stats.pauses, 90), max: q(stats.pauses, 100) },
    frames: lags.length, frame_size: "640x480", fps_while_watching: +(framesWhileWatching / (watchingMs / 1000)).toFixed(1),
    display_lag_ms: { p50: q(lags, 50), p99: q(lags, 99), max: q(lags, 100) },
  };
  await browser.close();
} finally {
  stopAll();
}
console.log(JSON.stringify(result, null, 2));
fs.rmSync(dir, { recursive: true, force: true });
