//! Numbers as messages show them. Rust writes an `f64` in plain digits, so a `1e308` typed into
//! a file came back in an error as 309 digits, which no banner on a tablet can show. [`Num`]
//! writes the shortest text that reads back to the same value, in exponent form from 10¹⁶ up
//! and below 10⁻⁵ (`1e308`, `-3.5e38`, `1e-320`), and in plain digits between (`4294967296`,
//! `0.2`), honouring a precision (`{:.1}`) there.

use std::fmt;

/// An `f64` to be shown to a person; see the module.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v.is_finite() && a != 0.0 && !(1e-5..1e16).contains(&a) {
            write!(f, "{v:e}")
        } else if let Some(p) = f.precision() {
            write!(f, "{v:.p$}")
        } else {
            write!(f, "{v}")
        }
    }
}

/// A time in seconds shown to the millisecond: window ends such as 0.30000000000000004 s
/// read 0.3, whole seconds read without decimals.
pub fn seconds(t: f64) -> Num {
    Num((t * 1000.0).round() / 1000.0)
}

#[cfg(test)]
mod tests {
    use super::Num;

    #[test]
    fn long_numbers_are_shown_in_exponent_form() {
        let shown = |v: f64| Num(v).to_string();
        assert_eq!(shown(1e308), "1e308");
        assert_eq!(shown(-1e308), "-1e308");
        assert_eq!(shown(f64::MAX), "1.7976931348623157e308");
        assert_eq!(shown(3.5e38), "3.5e38");
        assert_eq!(shown(1e-320), "1e-320");
        assert_eq!(shown(1e16), "1e16");
        assert_eq!(shown(9999999999999998.0), "9999999999999998");
        assert_eq!(shown(4294967296.0), "4294967296");
        assert_eq!(shown(0.2), "0.2");
        assert_eq!(shown(1e-5), "0.00001");
        assert_eq!(shown(7.0), "7");
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(-0.0), "-0");
        assert_eq!(shown(f64::INFINITY), "inf");
        assert_eq!(shown(f64::NAN), "NaN");
        // A precision applies to plain digits; exponent form stays exact.
        assert_eq!(format!("{:.1}", Num(83.33333)), "83.3");
        assert_eq!(format!("{:.0}", Num(1e300)), "1e300");
        // Every shown value reads back to itself.
        for v in [1e308, -3.5e38, 1e-320, 4294967296.0, 0.1 + 0.2, 1.7320508075688772, 123456.789e-10] {
            assert_eq!(shown(v).parse::<f64>().unwrap(), v);
        }
    }
}
