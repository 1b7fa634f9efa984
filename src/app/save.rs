//! Keeping what the viewer shows: the map of the shown window as PNG or as ROS `map_server`
//! PGM + YAML ([`crate::export`]), and the drill as a `.rmap` bundle. In the browser these are
//! downloads; natively they are files in the folder typed under "Save" (the working folder by
//! default).

use super::command::SaveKind;
use super::viewer::ViewerApp;

/// A file name made of the drill's name: letters, digits, `-` and `_` only.
pub fn file_stem(name: &str) -> String {
    let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
    let base = base.strip_suffix(".rmap").or_else(|| base.strip_suffix(".zip")).unwrap_or(base);
    let s: String =
        base.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '-' }).collect();
    let s = s.trim_matches('-').to_string();
    if s.is_empty() { "drill".to_string() } else { s }
}

/// A file a save writes: name, bytes, media type.
pub type SavedFile = (String, Vec<u8>, &'static str);

/// The files a save writes.
pub fn files_for(app: &ViewerApp, kind: SaveKind) -> Result<Vec<SavedFile>, String> {
    let session = app.session().ok_or("no drill is open")?;
    let stem = file_stem(&session.name);
    if kind == SaveKind::Bundle {
        return Ok(vec![(
            format!("{stem}.rmap"),
            crate::formats::bundle::write(&session.drill),
            "application/octet-stream",
        )]);
    }
    let (method, k, snap) = app.shown().ok_or("no map is shown yet")?;
    let stem = format!("{stem}-{method}-w{}", k + 1);
    Ok(match kind {
        SaveKind::Png => vec![(format!("{stem}.png"), crate::export::map_png(&snap.map), "image/png")],
        SaveKind::PgmYaml => {
            let pgm = format!("{stem}.pgm");
            let yaml = crate::export::map_yaml(&snap.map, &pgm).into_bytes();
            vec![
                (pgm, crate::export::map_pgm(&snap.map), "image/x-portable-graymap"),
                (format!("{stem}.yaml"), yaml, "application/yaml"),
            ]
        }
        SaveKind::Bundle => Vec::new(),
    })
}

fn kb(n: usize) -> String {
    if n >= 1 << 20 {
        format!("{:.1} MB", n as f64 / (1 << 20) as f64)
    } else {
        format!("{:.0} KB", (n as f64 / 1024.0).ceil())
    }
}

/// Saves and says what happened.
pub fn save(app: &mut ViewerApp, kind: SaveKind) -> String {
    let files = match files_for(app, kind) {
        Ok(f) => f,
        Err(e) => return format!("Nothing saved: {e}"),
    };
    let mut done = Vec::new();
    for (name, bytes, mime) in &files {
        match write(app, name, bytes, mime) {
            Ok(place) => done.push(format!("{place} ({})", kb(bytes.len()))),
            Err(e) => return format!("Could not save {name}: {e}"),
        }
    }
    format!("Saved {}", done.join(", "))
}

#[cfg(target_arch = "wasm32")]
fn write(_app: &ViewerApp, name: &str, bytes: &[u8], mime: &str) -> Result<String, String> {
    super::web::download(name, bytes, mime).map(|()| name.to_string())
}

#[cfg(not(target_arch = "wasm32"))]
fn write(app: &ViewerApp, name: &str, bytes: &[u8], _mime: &str) -> Result<String, String> {
    let dir = if app.save_dir.trim().is_empty() { "." } else { app.save_dir.trim() };
    let path = std::path::Path::new(dir).join(name);
    std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stems_are_safe_file_names() {
        assert_eq!(file_stem("field-b"), "field-b");
        assert_eq!(file_stem("/tmp/x/Field B.rmap"), "Field-B");
        assert_eq!(file_stem("Example: three responders, one minute"), "Example--three-responders--one-minute");
        assert_eq!(file_stem("../.."), "drill");
    }
}
