//! Round trips between the drill folder, the `.rmap` bundle and zips of the folder: the same
//! measurements, bit for bit.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Write;

mod folders;

use folders::{example, repo};
use rescuemap::drill::{BeaconEvent, Bounds, Drill, DrillConfig, Frame, NodeInfo, Polygon, PositionFix, Scan, Truth};
use rescuemap::formats::{self, Limits, bundle, folder};

fn load(files: Vec<(String, Vec<u8>)>) -> Drill {
    formats::load_files(files, &Limits::default()).unwrap().drill
}

/// Deterministic values with every awkward float shape: long fractions, tiny and large
/// magnitudes, negative zero, negative times.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

fn awkward_drill() -> Drill {
    let mut r = Lcg(7);
    let config = DrillConfig {
        name: "awkward, with \"quotes\" and ünïcode".to_string(),
        frame: Frame::Wgs84 { lat_deg: -27.210_867_3, lon_deg: 153.052_328_1 },
        window_s: 0.25,
        gps_sigma_m: 3f64.sqrt(),
        bounds: Some(Bounds { min_x: -1e3 / 3.0, min_y: -0.1, max_x: 1e6 + 0.5, max_y: 2f64.sqrt() }),
        start_unix_s: Some(1_793_696_400.0 + 1.0 / 3.0),
        ..DrillConfig::default()
    };
    let nodes: Vec<NodeInfo> = (0..4).map(|i| NodeInfo { name: format!("node-{i}"), lrs: i % 2 == 0 }).collect();
    let mut d = Drill { config, nodes, ..Drill::default() };
    for i in 0..200 {
        let node = (i % 4) as u16;
        let xy = match i % 7 {
            0 => None,
            1 => Some([-0.0, 1e-300]),
            _ => Some([r.range(-500.0, 500.0), r.range(-1e5, 1e5)]),
        };
        d.fixes.push(PositionFix {
            t_s: f64::from(i) * 0.1 + r.range(-0.05, 0.05) - 3.0,
            node,
            xy,
            indoor: i % 3 == 0,
        });
    }
    for i in 0..300u32 {
        let sender = (i % 4) as u16;
        let receiver = if i % 3 == 0 { None } else { Some(((i + 1) % 4) as u16) };
        d.beacons.push(BeaconEvent { t_ms: i64::from(i) * 37 - 500, sender, seq: i / 4, receiver });
    }
    for i in 0..50 {
        // Angles as a file would give them: typed degrees.
        let deg = |x: f64| ((x * 1000.0).round() / 1000.0).to_radians();
        d.scans.push(Scan {
            t_s: f64::from(i) * 0.2,
            node: 2 * (i % 2) as u16,
            yaw_rad: deg(r.range(-720.0, 720.0)),
            pitch_rad: deg(r.range(-15.0, 15.0)) as f32,
            roll_rad: deg(r.range(-15.0, 15.0)) as f32,
            angle_min_rad: deg(-135.0),
            angle_step_rad: deg(0.25),
            ranges_m: (0..1081).map(|_| r.range(-1.0, 40.0) as f32).collect(),
            xy: None,
        });
    }
    d.truth = Some(Truth {
        obstacles: vec![Polygon {
            exterior: vec![[0.1, 0.2], [10.0 / 3.0, 0.0], [5.0, 7.000_000_000_000_001]],
            holes: vec![vec![[1.0, 1.0], [2.0, 1.0], [1.5, 1.2]]],
        }],
        paths: vec![vec![[-1.0, -1.0], [1e-7, 123_456.789]]],
    });
    d.sort();
    d
}

#[test]
fn folder_bundle_folder_gives_identical_measurements() {
    let d1 = load(example());
    let b = bundle::write(&d1);
    let d2 = bundle::read("example.rmap", &b).unwrap();
    assert_eq!(d1, d2);
    let d3 = load(folder::write(&d2));
    assert_eq!(d1, d3);
    // And the folder files themselves come back byte for byte.
    let mut again = folder::write(&d3);
    again.sort();
    assert_eq!(again, example());
    // Through load_files too, under a .rmap name.
    assert_eq!(load(vec![("example.rmap".into(), b)]), d1);
}

#[test]
fn awkward_values_round_trip_exactly() {
    let d0 = awkward_drill();
    let d1 = load(folder::write(&d0));
    let d2 = load(folder::write(&d1));
    assert_eq!(d1, d2, "folder → read → write → read");
    assert_eq!(folder::write(&d1), folder::write(&d2));
    // Everything but the degree conversions is exact from the first write on; the angles
    // here come from typed degrees, so they are exact too.
    assert_eq!(d0, d1);
    assert_eq!(bundle::read("a.rmap", &bundle::write(&d1)).unwrap(), d1);
}

fn zip_of(files: &[(String, Vec<u8>)], prefix: &str) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    w.add_directory(prefix, opts).unwrap();
    for (name, bytes) in files {
        w.start_file(format!("{prefix}/{name}"), opts).unwrap();
        w.write_all(bytes).unwrap();
    }
    w.finish().unwrap().into_inner()
}

#[test]
fn zip_of_the_folder_loads_like_the_folder() {
    let files = example();
    let z = zip_of(&files, "example-drill");
    let from_zip = formats::load_files(vec![("example-drill.zip".into(), z)], &Limits::default()).unwrap();
    assert!(from_zip.warnings.is_empty(), "{:?}", from_zip.warnings);
    assert_eq!(from_zip.drill, load(files));
}

/// Committed bundles of the example drill in every format version this build reads. If the
/// newest one fails, the encoding of the types in `src/drill.rs` changed: bump
/// `bundle::VERSION` (and keep reading the older versions, or say in docs/formats.md that old
/// bundles must be re-packed), then write the new version's file with
/// `cargo test --no-default-features --test formats_roundtrip -- --ignored regenerate`.
#[test]
fn committed_bundles_of_every_version_still_read() {
    for version in 1..=bundle::VERSION {
        let path = repo(&format!("tests/fixtures/example-v{version}.rmap"));
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], bundle::MAGIC);
        assert_eq!(u16::from_le_bytes([bytes[8], bytes[9]]), version);
        let d = bundle::read("example.rmap", &bytes).unwrap();
        assert_eq!(d, load(example()), "version {version}");
        if version == bundle::VERSION {
            assert_eq!(bundle::write(&d), bytes);
        }
    }
}

#[test]
#[ignore = "writes tests/fixtures/example-vN.rmap for the newest version; run by hand, see above"]
fn regenerate() {
    let dir = repo("tests/fixtures");
    std::fs::create_dir_all(&dir).unwrap();
    let name = format!("example-v{}.rmap", bundle::VERSION);
    std::fs::write(dir.join(name), bundle::write(&load(example()))).unwrap();
}

#[test]
fn a_carmen_log_keeps_its_scan_poses_through_a_folder() {
    // The Intel log: 910 scans, each with the robot's own pose; written as a folder and read
    // back, every position is the same bits. Headings are written in degrees, and not every
    // f64 of radians is the conversion of some f64 of degrees, so a heading may come back one
    // or two units in the last place off (1e-12 rad is far below anything a scanner resolves).
    let path = repo("../shared/data/real/intel-corrected.log.gz");
    let bytes = std::fs::read(&path).unwrap();
    let original =
        formats::load_files(vec![("intel-corrected.log.gz".into(), bytes)], &Limits::default()).unwrap().drill;
    assert_eq!(original.scans.len(), 910);
    assert!(original.scans.iter().all(|s| s.xy.is_some()));
    let folder = formats::folder::write(&original);
    let back = formats::load_files(folder, &Limits::default()).unwrap().drill;
    assert_eq!(back.scans.len(), original.scans.len());
    for (i, (a, b)) in original.scans.iter().zip(&back.scans).enumerate() {
        assert_eq!((a.t_s, a.xy, &a.ranges_m), (b.t_s, b.xy, &b.ranges_m), "scan {i}");
        assert!((a.yaw_rad - b.yaw_rad).abs() < 1e-12, "scan {i}: yaw {} / {}", a.yaw_rad, b.yaw_rad);
    }
    assert_eq!(back.fixes, original.fixes);
}
