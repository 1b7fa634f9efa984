// Checks the built site in headless Chromium: (1) a tap on "Open…" (top left of the 1280×800
// layout) opens the browser's file chooser, and the files chosen there are loaded: the view
// changes from the sample drill to the example drill (scripts/map_pixels.py --changed compares
// the two screenshots' pixels); (2) it keeps working offline after the first visit: with the
// service worker in control, its cache must hold every file the build listed in dist/sw.js;
// then the web server is stopped (process SERVER_PID), the network turned off and the page
// reloaded, and the viewer must start again (the loading indicator gone, no crash message).
// First, (0): a browser without WebAssembly SIMD, which the viewer is built with, must get the
// page's message saying so (this Chromium has SIMD, so the page's probe is made to fail).
// Usage:
//   NODE_PATH=target/tools/node_modules node scripts/offline-check.cjs http://127.0.0.1:PORT/ OUT.png SERVER_PID
const { chromium } = require("playwright-core");
const { execFileSync } = require("child_process");

(async () => {
const [url, shot, serverPid] = process.argv.slice(2);
if (!serverPid) throw new Error("usage: offline-check.cjs URL OUT.png SERVER_PID");
const browser = await chromium.launch({
  executablePath: "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"],
});
{
  // The page's probe is WebAssembly.validate of a one-function SIMD module.
  const noSimd = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  await noSimd.addInitScript(() => { WebAssembly.validate = () => false; });
  const p = await noSimd.newPage();
  await p.goto(url);
  await p.waitForFunction(() => getComputedStyle(document.getElementById("crash")).display !== "none", null,
    { timeout: 30000 }).catch(() => { throw new Error("without SIMD, the page showed no message within 30 s"); });
  const text = await p.evaluate(() => document.getElementById("crash-text").textContent);
  if (!/no SIMD/.test(text)) throw new Error(`without SIMD, the page says: ${text}`);
  console.log(`without SIMD: the page says "${text}"`);
  await noSimd.close();
}
const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
const page = await context.newPage();
const started = async (label) => {
  // The page removes #loading once the wasm app runs; #crash shows only on a panic.
  // (A browser's own error page has neither, so the canvas must be there too.)
  await page.waitForFunction(() => document.getElementById("rescuemap-canvas") && !document.getElementById("loading"),
    null, { timeout: 120000 });
  const crashed = await page.evaluate(() => getComputedStyle(document.getElementById("crash")).display !== "none");
  if (crashed) throw new Error(`${label}: the viewer shows its crash message`);
};
await page.goto(url);
await started("online");
await page.waitForFunction(() => navigator.serviceWorker && navigator.serviceWorker.controller !== null, null,
  { timeout: 60000 }).catch(async () => { await page.reload(); await page.waitForFunction(
    () => navigator.serviceWorker.controller !== null, null, { timeout: 60000 }); });
// The picker: hand the example drill's files to the viewer's file input.
const fs = require("fs");
const path = require("path");
const dir = path.join(__dirname, "..", "sample-logs", "example-drill");
const files = fs.readdirSync(dir).filter((f) => fs.statSync(path.join(dir, f)).isFile()).map((f) => path.join(dir, f));
await page.waitForTimeout(2000);
const before = shot.replace(/\.png$/, "-before.png");
const after = shot.replace(/\.png$/, "-picked.png");
await page.screenshot({ path: before });
// egui acts on a press and release over a button it has seen the pointer reach, so move first.
const chooserEvent = page.waitForEvent("filechooser", { timeout: 30000 });
await page.mouse.move(111, 22);
await page.waitForTimeout(300);
await page.mouse.down();
await page.waitForTimeout(100);
await page.mouse.up();
const chooser = await chooserEvent;
await chooser.setFiles(files);
// Away from the button, so that its hover is not part of the comparison.
await page.mouse.move(640, 500);
await page.waitForTimeout(8000);
await page.screenshot({ path: after });
console.log(`picker: "Open…" opened the file chooser; ${files.length} files chosen`);
// Throws (and so fails the check) unless the view changed.
console.log(execFileSync("python3", [path.join(__dirname, "map_pixels.py"), "--changed", before, after]).toString().trim());
// Every file the build listed for offline use must be in the cache.
const sw = fs.readFileSync(path.join(__dirname, "..", "dist", "sw.js"), "utf8");
const listed = JSON.parse(sw.match(/const FILES = (\[[^\]]*\]);/)[1]).map((f) => new URL(f, url).href);
const cached = await page.evaluate(async () => {
  const keys = (await caches.keys()).filter((k) => k.startsWith("rescuemap "));
  const urls = keys.length === 1 ? (await (await caches.open(keys[0])).keys()).map((r) => r.url) : [];
  return { keys, urls };
});
if (cached.keys.length !== 1) throw new Error(`expected one rescuemap cache, found: ${cached.keys.join(", ") || "none"}`);
const missing = listed.filter((u) => !cached.urls.includes(u));
if (missing.length) throw new Error(`the cache lacks ${missing.length} of the ${listed.length} listed files: ${missing.join(", ")}`);
console.log(`online: service worker in control, cache ${cached.keys[0]} holds all ${listed.length} listed files`);
// Offline for real: the server is gone too, so nothing can come from the network however
// the browser routes the service worker's own requests.
process.kill(Number(serverPid));
await context.setOffline(true);
await page.reload();
await started("offline");
await page.waitForTimeout(3000);
await page.screenshot({ path: shot });
console.log(`offline: the viewer started again from the cache; screenshot ${shot}`);
await browser.close();
})().catch((e) => { console.error(`offline check failed: ${e.message}`); process.exit(1); });
