//! The command's own streams: its messages on standard error (progress, warnings) never stop
//! it, so a full standard error (`2>/dev/full`) leaves the map written and the command
//! successful.
#![allow(clippy::unwrap_used, clippy::expect_used)]

#[cfg(target_os = "linux")]
#[test]
fn a_full_standard_error_does_not_stop_fuse() {
    use std::process::{Command, Stdio};
    let out = std::env::temp_dir().join(format!("rescuemap-cli-streams-{}", std::process::id()));
    let drill = concat!(env!("CARGO_MANIFEST_DIR"), "/sample-logs/example-drill");
    let status = Command::new(env!("CARGO_BIN_EXE_rescuemap"))
        .args(["fuse", drill, "--map-out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create("/dev/full").unwrap())
        .status()
        .unwrap();
    let pgm = out.with_extension("pgm");
    let written = std::fs::metadata(&pgm).map(|m| m.len()).unwrap_or(0);
    for ext in ["pgm", "yaml", "png"] {
        let _ = std::fs::remove_file(out.with_extension(ext));
    }
    assert!(status.success(), "fuse with a full stderr: {status}");
    assert!(written > 0, "the map was not written");
}
