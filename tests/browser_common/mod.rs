//! What the browser tests and benchmarks share: a canvas to start the viewer on, a pause that
//! lets the browser run, a user's drop of files, and the percentiles the benchmarks print.
#![allow(dead_code, clippy::unwrap_used)]

use wasm_bindgen::JsCast;

pub fn document() -> web_sys::Document {
    web_sys::window().unwrap().document().unwrap()
}

pub async fn sleep_ms(ms: i32) {
    let p = js_sys::Promise::new(&mut |resolve, _| {
        web_sys::window().unwrap().set_timeout_with_callback_and_timeout_and_arguments_0(&resolve, ms).unwrap();
    });
    wasm_bindgen_futures::JsFuture::from(p).await.unwrap();
}

pub fn canvas(id: &str) -> web_sys::HtmlCanvasElement {
    let c = document().create_element("canvas").unwrap().dyn_into::<web_sys::HtmlCanvasElement>().unwrap();
    c.set_id(id);
    c.style().set_property("width", "1280px").unwrap();
    c.style().set_property("height", "800px").unwrap();
    document().body().unwrap().append_child(&c).unwrap();
    c
}

/// What a user's drop of these files dispatches on the canvas.
pub fn drop_files(target: &web_sys::HtmlCanvasElement, files: &[(&str, &[u8])]) {
    let dt = web_sys::DataTransfer::new().unwrap();
    for (name, bytes) in files {
        let parts = js_sys::Array::new();
        parts.push(&js_sys::Uint8Array::from(*bytes));
        let file = web_sys::File::new_with_u8_array_sequence(&parts, name).unwrap();
        dt.items().add_with_file(&file).unwrap();
    }
    for kind in ["dragenter", "dragover", "drop"] {
        let init = web_sys::DragEventInit::new();
        init.set_bubbles(true);
        init.set_cancelable(true);
        init.set_data_transfer(Some(&dt));
        let event = web_sys::DragEvent::new_with_event_init_dict(kind, &init).unwrap();
        target.dispatch_event(&event).unwrap();
    }
}

/// The value at fraction `p` of the sorted values (the nearest rank); NaN for none.
pub fn percentile(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(((v.len().saturating_sub(1)) as f64 * p).round() as usize).copied().unwrap_or(f64::NAN)
}
