//! The viewer in the browser: starting it on the page's canvas, the crash message that replaces
//! a blank canvas, the "Open…" file picker a tablet needs (a hidden `<input type=file multiple>`
//! read with `File.arrayBuffer()`), and downloads (a Blob behind a temporary `<a download>`).

use super::intake::{Delivery, Reads};
use super::viewer::ViewerApp;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

/// The id of the canvas in `web/index.html`.
pub const CANVAS_ID: &str = "rescuemap-canvas";

fn document() -> Option<web_sys::Document> {
    web_sys::window()?.document()
}

fn js_text(v: &JsValue) -> String {
    v.as_string().unwrap_or_else(|| format!("{v:?}"))
}

/// Shows `message` in the page's crash box and hides the canvas and the loading indicator.
pub fn show_crash(message: &str) {
    let Some(doc) = document() else { return };
    if let Some(el) = doc.get_element_by_id("loading") {
        el.remove();
    }
    if let Some(canvas) = doc.get_element_by_id(CANVAS_ID).and_then(|e| e.dyn_into::<web_sys::HtmlElement>().ok()) {
        let _ = canvas.style().set_property("display", "none");
    }
    if let Some(el) = doc.get_element_by_id("crash").and_then(|e| e.dyn_into::<web_sys::HtmlElement>().ok()) {
        if let Some(text) = doc.get_element_by_id("crash-text") {
            text.set_text_content(Some(message));
        } else {
            el.set_text_content(Some(message));
        }
        let _ = el.style().set_property("display", "block");
    }
}

/// Removes the loading indicator (the app is drawing).
pub fn hide_loading() {
    if let Some(el) = document().and_then(|d| d.get_element_by_id("loading")) {
        el.remove();
    }
}

/// A panic writes its message into the page (eframe's own hook, installed after this one,
/// logs it to the console and then calls this one).
fn install_panic_hook() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        show_crash(&format!(
            "The viewer stopped: {info}\n\nReload the page to start again. The drill files themselves are not changed."
        ));
        previous(info);
    }));
}

/// Starts the viewer on the page's canvas with the embedded sample drill. Called from the
/// binary's `main` on wasm32.
pub fn start_web() {
    install_panic_hook();
    wasm_bindgen_futures::spawn_local(async {
        if let Err(e) = start_on(CANVAS_ID, true).await {
            show_crash(&format!("The viewer could not start: {e}"));
        }
    });
}

/// Starts a viewer on the canvas with this id; with `sample`, on the embedded sample drill.
pub async fn start_on(canvas_id: &str, sample: bool) -> Result<eframe::WebRunner, String> {
    let canvas = document()
        .and_then(|d| d.get_element_by_id(canvas_id))
        .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        .ok_or_else(|| format!("the page has no <canvas id=\"{canvas_id}\">"))?;
    without_multisampling(&canvas);
    let runner = eframe::WebRunner::new();
    runner
        .start(
            canvas,
            eframe::WebOptions::default(),
            Box::new(move |cc| {
                let initial = if sample { super::sample_drill() } else { None };
                Ok(Box::new(ViewerApp::new(cc, initial)))
            }),
        )
        .await
        .map_err(|e| js_text(&e))?;
    hide_loading();
    Ok(runner)
}

/// Creates the canvas's WebGL2 context without multisampling (nor depth or stencil buffers),
/// before eframe asks for it. eframe asks with the browser's default attributes, which
/// multisample every pixel of the canvas (four samples to a pixel); egui smooths its own edges
/// (its meshes feather them by a pixel), so that only adds to each frame's work, which a
/// software renderer pays in full (a third of the frame rate in headless Chromium:
/// docs/performance.md, "heavy"). A canvas keeps the context it was first asked for, whatever
/// attributes later asks give, so eframe draws into this one (tests/browser_app.rs checks
/// it). Where there is no WebGL2, nothing is created and eframe takes WebGL 1 as before.
fn without_multisampling(canvas: &web_sys::HtmlCanvasElement) {
    let attributes = web_sys::WebGlContextAttributes::new();
    attributes.set_antialias(false);
    attributes.set_depth(false);
    attributes.set_stencil(false);
    let _ = canvas.get_context_with_context_options("webgl2", &attributes);
}

/// The hidden file input behind "Open…".
#[derive(Debug)]
pub struct FilePicker {
    input: web_sys::HtmlInputElement,
    _on_change: Closure<dyn FnMut(web_sys::Event)>,
}

impl FilePicker {
    pub fn new(ctx: &egui::Context, reads: Reads) -> Result<FilePicker, String> {
        let doc = document().ok_or("no document")?;
        let input = doc
            .create_element("input")
            .map_err(|e| js_text(&e))?
            .dyn_into::<web_sys::HtmlInputElement>()
            .map_err(|_| "not an input element".to_string())?;
        input.set_type("file");
        input.set_multiple(true);
        input.set_id("rescuemap-file-input");
        let _ = input.style().set_property("display", "none");
        let (ctx, target) = (ctx.clone(), input.clone());
        let on_change = Closure::<dyn FnMut(web_sys::Event)>::new(move |_e: web_sys::Event| {
            let Some(list) = target.files() else { return };
            let files: Vec<web_sys::File> = (0..list.length()).filter_map(|i| list.get(i)).collect();
            // Let the same file be picked again later.
            target.set_value("");
            if files.is_empty() {
                return;
            }
            let sizes: Vec<(String, u64)> = files.iter().map(|f| (f.name(), f.size() as u64)).collect();
            let total = sizes.iter().map(|(_, b)| b).sum();
            let ctx = ctx.clone();
            // The read takes its turn now, as the dialog closes: after the drops before it.
            let ticket = reads.begin(super::intake::files_text(files.len(), Some(total)));
            if let Some(refused) = super::intake::refused_by_size(sizes.iter().map(|(n, b)| (n.as_str(), *b))) {
                ticket.deliver(refused);
                ctx.request_repaint();
                return;
            }
            ctx.request_repaint();
            wasm_bindgen_futures::spawn_local(async move {
                ticket.deliver(read_files(files).await);
                ctx.request_repaint();
            });
        });
        input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
        doc.body().ok_or("no body")?.append_child(&input).map_err(|e| js_text(&e))?;
        Ok(FilePicker { input, _on_change: on_change })
    }

    /// Opens the browser's file dialog (must run inside a user gesture, which a click is).
    pub fn open(&self) {
        self.input.click();
    }
}

async fn read_files(files: Vec<web_sys::File>) -> Delivery {
    let mut out = Vec::new();
    for f in files {
        let name = f.name();
        match wasm_bindgen_futures::JsFuture::from(f.array_buffer()).await {
            Ok(buf) => out.push((name, js_sys::Uint8Array::new(&buf).to_vec())),
            Err(e) => return Delivery::Failed(format!("{name}: the browser could not read the file: {}", js_text(&e))),
        }
    }
    Delivery::Files(out)
}

/// Offers `bytes` as a download named `name`.
pub fn download(name: &str, bytes: &[u8], mime: &str) -> Result<(), String> {
    let doc = document().ok_or("no document")?;
    let parts = js_sys::Array::new();
    parts.push(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(mime);
    let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options).map_err(|e| js_text(&e))?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(|e| js_text(&e))?;
    let a = doc
        .create_element("a")
        .map_err(|e| js_text(&e))?
        .dyn_into::<web_sys::HtmlAnchorElement>()
        .map_err(|_| "not an anchor".to_string())?;
    a.set_href(&url);
    a.set_download(name);
    let _ = a.style().set_property("display", "none");
    let body = doc.body().ok_or("no body")?;
    body.append_child(&a).map_err(|e| js_text(&e))?;
    a.click();
    a.remove();
    // Revoke later: some browsers start reading the Blob after the click returns.
    let revoke = Closure::once_into_js(move || {
        let _ = web_sys::Url::revoke_object_url(&url);
    });
    if let Some(w) = web_sys::window() {
        let _ = w.set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 10_000);
    }
    Ok(())
}
