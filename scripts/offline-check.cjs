// Checks the built site in headless Chromium: (1) a tap on "Open…" (top left of the 1280×800
// layout) opens the browser's file chooser, and the files chosen there are loaded: the drawn
// map changes from the sample drill to the example drill; (2) it keeps working offline after the first visit: with the service worker in
// control, the network is turned off and the page reloaded, and the viewer must start again
// (the loading indicator gone, no crash message). Usage:
//   NODE_PATH=target/tools/node_modules node scripts/offline-check.cjs http://127.0.0.1:PORT/ OUT.png
const { chromium } = require("playwright-core");

(async () => {
const [url, shot] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"],
});
const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
const page = await context.newPage();
const started = async (label) => {
  // The page removes #loading once the wasm app runs; #crash shows only on a panic.
  await page.waitForFunction(() => !document.getElementById("loading"), null, { timeout: 120000 });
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
const before = await page.screenshot();
// egui acts on a press and release over a button it has seen the pointer reach, so move first.
const chooserEvent = page.waitForEvent("filechooser", { timeout: 30000 });
await page.mouse.move(111, 22);
await page.waitForTimeout(300);
await page.mouse.down();
await page.waitForTimeout(100);
await page.mouse.up();
const chooser = await chooserEvent;
await chooser.setFiles(files);
await page.waitForTimeout(8000);
const after = await page.screenshot();
let differ = 0;
for (let i = 0; i < Math.min(before.length, after.length); i++) if (before[i] !== after[i]) differ++;
const share = differ / before.length;
console.log(`picker: "Open…" opened the file chooser; ${files.length} files chosen; ${(100 * share).toFixed(1)} % of the screenshot bytes changed`);
// PNG bytes of two different maps differ almost everywhere; the same map redrawn differs in
// few bytes (a clock, a progress bar). A tenth is far from both.
if (share < 0.1) throw new Error("the picked drill did not change the view");
fs.writeFileSync(shot.replace(/\.png$/, "-picked.png"), after);
const cached = await page.evaluate(async () => {
  const keys = await caches.keys();
  const files = keys.length ? await (await caches.open(keys[0])).keys() : [];
  return { keys, files: files.length };
});
console.log(`online: service worker in control, cache ${cached.keys.join(", ")} with ${cached.files} files`);
await context.setOffline(true);
await page.reload();
await started("offline");
await page.waitForTimeout(3000);
await page.screenshot({ path: shot });
console.log(`offline: the viewer started again from the cache; screenshot ${shot}`);
await browser.close();
})().catch((e) => { console.error(`offline check failed: ${e.message}`); process.exit(1); });
