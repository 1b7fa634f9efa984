//! Minimal SVG line charts for the results report: time on x, a rate in percent on y, one
//! line per series with a shaded band for its spread.

use std::fmt::Write;

/// One line of a chart.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub colour: &'static str,
    /// (x, mean, spread) points; the band is mean ± spread.
    pub points: Vec<(f64, f64, f64)>,
}

const W: f64 = 640.0;
const H: f64 = 360.0;
const L: f64 = 56.0;
const R: f64 = 150.0;
const T: f64 = 30.0;
const B: f64 = 44.0;

/// A chart of rates (0–1 shown as percent) over time in seconds, y from `y_min` to 1.
pub fn rate_chart(title: &str, x_label: &str, series: &[Series], y_min: f64) -> String {
    let x_max = series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).fold(1.0f64, f64::max);
    let px = |x: f64| L + (W - L - R) * x / x_max;
    let py = |y: f64| T + (H - T - B) * (1.0 - (y.clamp(y_min, 1.0) - y_min) / (1.0 - y_min));
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
    let _ = writeln!(s, r#"<text x="{L}" y="18" font-size="14" font-weight="bold">{}</text>"#, escape(title));
    // Grid and axes.
    let steps = ((1.0 - y_min) / 0.05).round() as usize;
    for i in 0..=steps {
        let y = y_min + i as f64 * 0.05;
        let (x2, yy, tx, ty, pct) = (W - R, py(y), L - 6.0, py(y) + 4.0, 100.0 * y);
        let _ = writeln!(
            s,
            r##"<line x1="{L}" x2="{x2}" y1="{yy:.1}" y2="{yy:.1}" stroke="#ddd"/><text x="{tx}" y="{ty:.1}" text-anchor="end">{pct:.0} %</text>"##
        );
    }
    let x_step = nice_step(x_max);
    let mut x = 0.0;
    while x <= x_max + 1e-9 {
        let (xx, y2, ty) = (px(x), H - B, H - B + 16.0);
        let _ = writeln!(
            s,
            r##"<line x1="{xx:.1}" x2="{xx:.1}" y1="{T}" y2="{y2}" stroke="#eee"/><text x="{xx:.1}" y="{ty}" text-anchor="middle">{x:.0}</text>"##
        );
        x += x_step;
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
        (L + W - R) / 2.0,
        H - 8.0,
        escape(x_label)
    );
    for (i, ser) in series.iter().enumerate() {
        if ser.points.is_empty() {
            continue;
        }
        let upper: Vec<String> = ser.points.iter().map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1 + p.2))).collect();
        let lower: Vec<String> =
            ser.points.iter().rev().map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1 - p.2))).collect();
        let _ = writeln!(
            s,
            r#"<polygon points="{} {}" fill="{}" fill-opacity="0.15" stroke="none"/>"#,
            upper.join(" "),
            lower.join(" "),
            ser.colour
        );
        let line: Vec<String> = ser.points.iter().map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1))).collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="2"/>"#,
            line.join(" "),
            ser.colour
        );
        let ly = T + 10.0 + 18.0 * i as f64;
        let (x1, x2, tx, ty, colour, label) =
            (W - R + 12.0, W - R + 32.0, W - R + 38.0, ly + 4.0, ser.colour, escape(&ser.label));
        let _ = writeln!(
            s,
            r#"<line x1="{x1}" x2="{x2}" y1="{ly}" y2="{ly}" stroke="{colour}" stroke-width="3"/><text x="{tx}" y="{ty}">{label}</text>"#
        );
    }
    s.push_str("</svg>\n");
    s
}

fn nice_step(max: f64) -> f64 {
    let raw = max / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|&s| s >= raw).unwrap_or(raw)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_has_one_line_and_band_per_series() {
        let s = Series { label: "a<b".into(), colour: "#123456", points: vec![(0.0, 0.8, 0.01), (100.0, 0.9, 0.02)] };
        let svg = rate_chart("CRR", "time (s)", &[s.clone(), s], 0.5);
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert_eq!(svg.matches("<polygon").count(), 2);
        assert!(svg.contains("a&lt;b") && svg.ends_with("</svg>\n"));
        assert_eq!(nice_step(600.0), 100.0);
    }
}
