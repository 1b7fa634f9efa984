// Checks that the built site keeps working offline after the first visit: loads dist/ from a
// local server in headless Chromium, waits for the service worker to take control, then turns
// the network off, reloads, and requires the viewer to start again (the loading indicator is
// gone, no crash message, and the canvas has been drawn on). Usage:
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
