// Debian's Chromium for the tests and the benchmark, driven by puppeteer-core: the browser is
// the system's (chromium-headless-shell), never a download.
import fs from "node:fs";
import puppeteer from "puppeteer-core";

export const CHROMIUM = ["/usr/bin/chromium-headless-shell", "/usr/lib/chromium/headless_shell",
  "/usr/bin/chromium"].find((p) => fs.existsSync(p));

export async function launch() {
  if (!CHROMIUM) {
    throw new Error("no Chromium: apt-get install chromium-headless-shell (deploy/install.sh)");
  }
  return puppeteer.launch({
    executablePath: CHROMIUM,
    headless: "shell",
    args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
           "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
           "--disable-backgrounding-occluded-windows"],
  });
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export function arg(name, fallback) {
  const i = process.argv.indexOf(name);
  if (i >= 0 && i + 1 < process.argv.length) return process.argv[i + 1];
  if (fallback === undefined) throw new Error(`missing ${name}`);
  return fallback;
}
