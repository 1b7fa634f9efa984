//! Malformed scenarios are refused with an error that names the field, never a panic.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rescuemap::sim::{Scenario, SimError, simulate};
use serde_json::{Value, json};

fn base() -> Value {
    let p = format!("{}/scenarios/campus-indoor.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The error for the base scenario changed by `edit`, from parsing or else from simulating.
fn error_of(edit: impl FnOnce(&mut Value)) -> SimError {
    let mut v = base();
    edit(&mut v);
    match Scenario::from_json(&v.to_string()) {
        Err(e) => e,
        Ok(mut s) => {
            s.duration_s = s.duration_s.min(5.0);
            match simulate(&s, 1) {
                Err(e) => e,
                Ok(_) => panic!("the scenario should have been refused"),
            }
        }
    }
}

fn field_of(e: &SimError) -> String {
    match e {
        SimError::Field { field, .. } => field.clone(),
        SimError::Json { message, .. } => format!("json: {message}"),
    }
}

#[test]
fn each_mistake_names_its_field() {
    type Edit = Box<dyn FnOnce(&mut Value)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("team.nodes", Box::new(|v| v["team"]["nodes"] = json!(0))),
        ("team.lrs_nodes", Box::new(|v| v["team"]["lrs_nodes"] = json!(11))),
        ("paths.edges", Box::new(|v| v["paths"]["edges"] = json!([]))),
        ("paths.vertices", Box::new(|v| v["paths"]["vertices"] = json!([]))),
        ("bounds", Box::new(|v| v["bounds"]["max_x"] = json!(-1.0))),
        ("duration_s", Box::new(|v| v["duration_s"] = json!(-5))),
        ("start", Box::new(|v| v["start"] = json!("noon"))),
        ("sensors.gps.sigma_m", Box::new(|v| v["sensors"] = json!({"gps": {"sigma_m": -1}}))),
        ("sensors.lrs.rate_hz", Box::new(|v| v["sensors"] = json!({"lrs": {"rate_hz": 0}}))),
        (
            "sensors.lrs.tilt_max_deg",
            Box::new(|v| v["sensors"] = json!({"lrs": {"tilt_min_deg": 30, "tilt_max_deg": 20}})),
        ),
        ("radio.path_loss_exponent", Box::new(|v| v["radio"] = json!({"path_loss_exponent": 0}))),
        ("map.cell_m", Box::new(|v| v["map"] = json!({"cell_m": 0}))),
        ("map.lrs_max_range_m", Box::new(|v| v["map"] = json!({"lrs_max_range_m": 31}))),
        ("buildings[1].outline", Box::new(|v| v["buildings"][1]["outline"] = json!([[0, 0], [1, 1]]))),
        ("buildings[0].corridors[0][1]", Box::new(|v| v["buildings"][0]["corridors"][0][1] = json!([125, 33.5]))),
        ("paths.vertices[1]", Box::new(|v| v["paths"]["vertices"][1]["xy"] = json!([500, 14]))),
        ("paths.vertices[3]", Box::new(|v| v["paths"]["vertices"][3]["xy"] = json!([90, 40]))),
        ("paths.edges[0][1]", Box::new(|v| v["paths"]["edges"][0][1] = json!("nowhere"))),
        ("paths.edges[4][1]", Box::new(|v| v["paths"]["edges"][4] = json!(["x14y14", "x80p5y14", "x14y14"]))),
        (
            "paths.edges",
            Box::new(|v| {
                // Cut the graph in two: drop the inner loop's links to the ring.
                v["paths"]["edges"][1] = json!(["x62y55", "x62y70"]);
                v["paths"]["vertices"].as_array_mut().unwrap().push(json!({"id": "x62y70", "xy": [62, 70]}));
                v["paths"]["edges"].as_array_mut().unwrap().retain(|c| c != &json!(["x116y55", "x62y55", "x62y88"]));
            }),
        ),
        (
            "paths.edges[0][2]",
            Box::new(|v| {
                // A straight street through building N.
                v["paths"]["vertices"].as_array_mut().unwrap().push(json!({"id": "in", "xy": [60, 70]}));
                v["paths"]["edges"].as_array_mut().unwrap().push(json!(["x116y55", "x62y55", "in"]));
                v["paths"]["edges"][0] = json!(["x14y14", "x80p5y14", "x62y88"]);
            }),
        ),
        (
            "team.mobility",
            Box::new(|v| {
                v["team"]["mobility"] =
                    json!({"model": "emergency", "relief": "x14y14", "exploration": 4, "conveyance": 4})
            }),
        ),
        (
            "team.mobility.relief",
            Box::new(|v| {
                v["team"]["mobility"] =
                    json!({"model": "emergency", "relief": "x0y0", "exploration": 5, "conveyance": 5})
            }),
        ),
        (
            "team.mobility.relief",
            Box::new(|v| {
                v["team"]["mobility"] =
                    json!({"model": "emergency", "relief": "x37p5y35", "exploration": 5, "conveyance": 5})
            }),
        ),
        ("json: unknown field `speed`", Box::new(|v| v["team"]["speed"] = json!(2))),
        (
            "json: unknown field `dwell`",
            Box::new(|v| {
                v["team"]["mobility"] =
                    json!({"model": "emergency", "relief": "x14y14", "exploration": 5, "conveyance": 5, "dwell": 10})
            }),
        ),
        (
            "json: unknown field `relief`",
            Box::new(|v| v["team"]["mobility"] = json!({"model": "random", "relief": "x14y14"})),
        ),
        (
            "json: missing field `team`",
            Box::new(|v| {
                v.as_object_mut().unwrap().remove("team");
            }),
        ),
    ];
    for (want, edit) in cases {
        let e = error_of(edit);
        let got = field_of(&e);
        println!("{want:<32} -> {e}");
        assert!(got.starts_with(want), "expected {want}, got {got} ({e})");
    }
}

#[test]
fn bad_json_reports_line_and_column() {
    let e = Scenario::from_json("{\n  \"name\": \"x\",\n  oops\n}").unwrap_err();
    println!("{e}");
    assert!(matches!(e, SimError::Json { line: 3, .. }), "{e:?}");
}
