//! `truth.geojson`: the ground truth of a simulated or surveyed site, in the drill frame
//! (metres), used to score maps (the recognition rates of the paper's Section VI).
//!
//! Polygon and MultiPolygon features with `"kind": "obstacle"` are obstacle area, their holes
//! movable area; LineString features with `"kind": "path"` are walkable paths. Other features
//! are ignored with a warning. Rings are kept open (GeoJSON's repeated closing point is
//! dropped on reading and added again on writing).

use serde::Deserialize;
use serde_json::{Map, Value, json};

use super::error::{At, ErrorKind, FormatError};
use crate::drill::{Polygon, Truth};

#[derive(Deserialize)]
struct CollectionJson {
    #[serde(rename = "type")]
    kind: String,
    features: Vec<FeatureJson>,
}

#[derive(Deserialize)]
struct FeatureJson {
    #[serde(default)]
    geometry: Option<GeometryJson>,
    #[serde(default)]
    properties: Option<Map<String, Value>>,
}

#[derive(Deserialize)]
struct GeometryJson {
    #[serde(rename = "type")]
    kind: String,
    #[serde(default)]
    coordinates: Value,
}

fn point(v: &Value) -> Option<[f64; 2]> {
    let a = v.as_array()?;
    let x = a.first()?.as_f64()?;
    let y = a.get(1)?.as_f64()?;
    (x.is_finite() && y.is_finite()).then_some([x, y])
}

fn line_string(v: &Value) -> Option<Vec<[f64; 2]>> {
    v.as_array()?.iter().map(point).collect()
}

fn ring(v: &Value) -> Option<Vec<[f64; 2]>> {
    let mut r = line_string(v)?;
    if r.len() > 1 && r.first() == r.last() {
        r.pop();
    }
    (r.len() >= 3).then_some(r)
}

fn polygon(v: &Value) -> Option<Polygon> {
    let rings: Vec<Vec<[f64; 2]>> = v.as_array()?.iter().map(ring).collect::<Option<_>>()?;
    let mut rings = rings.into_iter();
    Some(Polygon { exterior: rings.next()?, holes: rings.collect() })
}

/// Reads a truth FeatureCollection; the warnings say what was ignored.
pub(crate) fn read(file: &str, bytes: &[u8]) -> Result<(Truth, Vec<String>), FormatError> {
    let bytes = super::text::strip_bom(bytes);
    if super::text::is_blank(bytes) {
        return Err(FormatError::empty(file, "a GeoJSON FeatureCollection"));
    }
    let c: CollectionJson = serde_json::from_slice(bytes).map_err(|e| {
        let kind = match e.classify() {
            serde_json::error::Category::Eof => ErrorKind::Truncated,
            serde_json::error::Category::Data => ErrorKind::BadValue,
            _ => ErrorKind::Corrupt,
        };
        let msg = e.to_string();
        let msg = msg.split(" at line ").next().unwrap_or(&msg).to_string();
        FormatError::line(file, e.line().max(1) as u64, kind, format!("expected a GeoJSON FeatureCollection: {msg}"))
    })?;
    if c.kind != "FeatureCollection" {
        return Err(FormatError::line(
            file,
            1,
            ErrorKind::Header,
            format!("\"type\" is \"{}\": expected \"FeatureCollection\"", super::text::excerpt(&c.kind)),
        ));
    }
    let mut truth = Truth::default();
    let mut ignored = 0usize;
    for (i, f) in c.features.iter().enumerate() {
        let kind = f.properties.as_ref().and_then(|p| p.get("kind")).and_then(Value::as_str);
        // `shape`: what the geometry needs besides finite positions.
        let bad = |what: &str, shape: &str| {
            FormatError::new(
                file,
                At::Item(format!("feature {i}")),
                ErrorKind::BadValue,
                format!("{what}: expected finite [x, y] positions, {shape}"),
            )
        };
        let rings = "rings of at least 3 points";
        match (kind, f.geometry.as_ref().map(|g| g.kind.as_str())) {
            (Some("obstacle"), Some("Polygon")) => {
                let g = f.geometry.as_ref().map_or(&Value::Null, |g| &g.coordinates);
                truth.obstacles.push(polygon(g).ok_or_else(|| bad("obstacle Polygon", rings))?);
            }
            (Some("obstacle"), Some("MultiPolygon")) => {
                let g = f.geometry.as_ref().map_or(&Value::Null, |g| &g.coordinates);
                let polys: Option<Vec<Polygon>> = g.as_array().and_then(|a| a.iter().map(polygon).collect());
                truth.obstacles.extend(polys.ok_or_else(|| bad("obstacle MultiPolygon", rings))?);
            }
            (Some("path"), Some("LineString")) => {
                let g = f.geometry.as_ref().map_or(&Value::Null, |g| &g.coordinates);
                let p = line_string(g)
                    .filter(|p| p.len() >= 2)
                    .ok_or_else(|| bad("path LineString", "at least 2 of them"))?;
                truth.paths.push(p);
            }
            _ => ignored += 1,
        }
    }
    let mut warnings = Vec::new();
    if ignored > 0 {
        warnings.push(format!(
            "{file}: ignored {ignored} features that are neither an obstacle (Multi)Polygon nor a path LineString"
        ));
    }
    Ok((truth, warnings))
}

fn closed(r: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v = r.to_vec();
    if let Some(&first) = r.first()
        && r.last() != Some(&first)
    {
        v.push(first);
    }
    v
}

/// The truth as a GeoJSON FeatureCollection.
pub(crate) fn write(t: &Truth) -> Vec<u8> {
    let mut features = Vec::new();
    for p in &t.obstacles {
        let rings: Vec<Vec<[f64; 2]>> = std::iter::once(&p.exterior).chain(&p.holes).map(|r| closed(r)).collect();
        features.push(json!({
            "type": "Feature",
            "properties": { "kind": "obstacle" },
            "geometry": { "type": "Polygon", "coordinates": rings },
        }));
    }
    for path in &t.paths {
        features.push(json!({
            "type": "Feature",
            "properties": { "kind": "path" },
            "geometry": { "type": "LineString", "coordinates": path },
        }));
    }
    let fc = json!({ "type": "FeatureCollection", "features": features });
    let mut bytes = serde_json::to_vec(&fc).unwrap_or_default();
    bytes.push(b'\n');
    bytes
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn reads_obstacles_holes_and_paths() {
        let g = br#"{"type":"FeatureCollection","features":[
          {"type":"Feature","properties":{"kind":"obstacle"},"geometry":{"type":"Polygon","coordinates":[
            [[0,0],[10,0],[10,10],[0,10],[0,0]], [[4,4],[6,4],[6,6],[4,4]]]}},
          {"type":"Feature","properties":{"kind":"obstacle"},"geometry":{"type":"MultiPolygon","coordinates":[
            [[[20,0],[21,0],[21,1]]], [[[30,0],[31,0],[31,1],[30,0]]]]}},
          {"type":"Feature","properties":{"kind":"path"},"geometry":{"type":"LineString","coordinates":[[0,-1,5],[10,-1]]}},
          {"type":"Feature","properties":{"name":"flag"},"geometry":{"type":"Point","coordinates":[1,2]}}]}"#;
        let (t, w) = read("truth.geojson", g).unwrap();
        // 1 Polygon + 2 from the MultiPolygon; 1 path; the Point is ignored.
        assert_eq!(t.obstacles.len(), 3);
        assert_eq!(t.obstacles[0].exterior.len(), 4);
        assert_eq!(t.obstacles[0].holes.len(), 1);
        assert!(t.is_obstacle(1.0, 1.0) && !t.is_obstacle(5.0, 5.0));
        assert_eq!(t.paths, vec![vec![[0.0, -1.0], [10.0, -1.0]]]);
        assert_eq!(w.len(), 1);
        let (back, _) = read("truth.geojson", &write(&t)).unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn bad_geometry_names_the_feature() {
        let g = br#"{"type":"FeatureCollection","features":[
          {"type":"Feature","properties":{"kind":"obstacle"},"geometry":{"type":"Polygon","coordinates":[[[0,0],[1,"x"],[1,1]]]}}]}"#;
        let e = read("truth.geojson", g).unwrap_err();
        assert!(e.to_string().starts_with("truth.geojson feature 0: obstacle Polygon"), "{e}");
        // A path of one point: what a path needs, not what a ring does.
        let g = br#"{"type":"FeatureCollection","features":[
          {"type":"Feature","properties":{"kind":"path"},"geometry":{"type":"LineString","coordinates":[[0,0]]}}]}"#;
        let e = read("truth.geojson", g).unwrap_err();
        assert_eq!(
            e.to_string(),
            "truth.geojson feature 0: path LineString: expected finite [x, y] positions, at least 2 of them"
        );
    }
}
