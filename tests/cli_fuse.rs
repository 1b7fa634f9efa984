//! `rescuemap fuse` on drills that hold nothing to map: refused with the reason, no map written.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

/// Runs `rescuemap fuse DRILL --map-out OUT`; (success, standard error, whether a map was written).
fn fuse(drill: &Path, out: &Path) -> (bool, String, bool) {
    let o = Command::new(env!("CARGO_BIN_EXE_rescuemap"))
        .arg("fuse")
        .arg(drill)
        .arg("--map-out")
        .arg(out)
        .output()
        .unwrap();
    let written = out.with_extension("pgm").exists();
    (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned(), written)
}

#[test]
fn a_drill_without_positions_is_refused_with_the_reason() {
    let dir = std::env::temp_dir().join(format!("rescuemap-cli-fuse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A receiver that never got a fix: the warning says the log adds no position, then the
    // refusal.
    let nmea = dir.join("n01.nmea");
    std::fs::write(&nmea, "$GPRMC,,V,,,,,,,,,,N*53\r\n$GPRMC,,V,,,,,,,,,,N*53\r\n").unwrap();
    let (ok, stderr, written) = fuse(&nmea, &dir.join("map-a"));
    assert!(!ok && !written, "{stderr}");
    assert!(stderr.contains("n01.nmea: none of its 2 GGA/RMC sentences gives a GPS fix to use"), "{stderr}");
    assert!(stderr.contains("nothing to map:") && stderr.contains("holds no position, neither a fix nor"), "{stderr}");
    // A drill folder of drill.json alone (a drill the viewer opens to add logs to later).
    let folder = dir.join("open");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(
        folder.join("drill.json"),
        r#"{"format": "rescuemap-drill/1", "nodes": [{"id": "n01", "lrs": true}]}"#,
    )
    .unwrap();
    let refused = |map: &str| {
        let (ok, stderr, written) = fuse(&folder, &dir.join(map));
        assert!(!ok && !written && stderr.contains("nothing to map:"), "{map}: {stderr}");
    };
    refused("map-b");
    // Rows that say "no fix" only, and scans without a pose of their own.
    std::fs::write(folder.join("positions.csv"), "t,node,x,y,indoor\n0,n01,,,0\n1,n01,,,0\n").unwrap();
    refused("map-c");
    std::fs::write(
        folder.join("scans.csv"),
        "t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n0.5,n01,0,0,0,-90,90,3 3 3\n",
    )
    .unwrap();
    refused("map-d");
    // One fix is something to map.
    std::fs::write(folder.join("positions.csv"), "t,node,x,y,indoor\n0,n01,,,0\n1,n01,2,3,0\n").unwrap();
    let (ok, stderr, written) = fuse(&folder, &dir.join("map-e"));
    assert!(ok && written, "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}
