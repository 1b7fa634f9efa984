// rescuemap's service worker: keeps the viewer working offline after the first visit.
//
// The build stamps CACHE (crate version and a hash of the built files) and FILES (every file in
// dist/) into this copy (scripts/stamp-sw.sh, a Trunk post_build hook). A new release is a new
// sw.js, so the browser installs it, it fills a new cache, and the old caches are deleted: no
// stale wasm next to a new page. The files keep their names from one release to the next
// (Trunk.toml: filehash = false), so they are fetched past the browser's HTTP cache: a server
// that sends no Cache-Control could otherwise hand the new cache the old release's wasm.
// Caches belong to the whole origin: each copy of the viewer on it (/stable/, /training/) keeps
// its own, named after its scope, and clears only its own old ones (and those of releases that
// named theirs "rescuemap-<version>").
const PREFIX = "rescuemap " + new URL(self.registration.scope).pathname + " ";
const CACHE = PREFIX + "__CACHE_VERSION__";
const FILES = __PRECACHE_FILES__;

self.addEventListener("install", (event) => {
  event.waitUntil(
    caches.open(CACHE)
      .then((cache) => cache.addAll(FILES.map((f) => new Request(f, { cache: "reload" }))))
      .then(() => self.skipWaiting())
  );
});

self.addEventListener("activate", (event) => {
  event.waitUntil(
    caches.keys()
      .then((keys) => Promise.all(keys
        .filter((k) => (k.startsWith(PREFIX) || k.startsWith("rescuemap-")) && k !== CACHE)
        .map((k) => caches.delete(k))))
      .then(() => self.clients.claim())
  );
});

// Cache first (the files of one release never change), the network for anything else.
self.addEventListener("fetch", (event) => {
  const request = event.request;
  if (request.method !== "GET" || new URL(request.url).origin !== self.location.origin) {
    return;
  }
  event.respondWith((async () => {
    const cache = await caches.open(CACHE);
    const hit = await cache.match(request, { ignoreSearch: true });
    if (hit) {
      return hit;
    }
    try {
      return await fetch(request);
    } catch (error) {
      if (request.mode === "navigate") {
        const page = await cache.match("./");
        if (page) {
          return page;
        }
      }
      throw error;
    }
  })());
});
