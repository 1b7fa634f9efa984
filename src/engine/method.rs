//! The mapping methods compared on the same logs.
//!
//! - `adaptive`: the paper's method, weights estimated online (Eq. 5, 6), with anti-aliasing.
//! - `empirical`: Section V-B-2's fixed weights, w_p:o = w_p:m = w_c:m = 1 and a smaller w_c:o.
//!   The paper derives w_c:o from "average likelihood values and the standard deviation of GPS
//!   errors" without giving the formula; we use w_c:o = ½ · min(1, mean H_c:m / mean H_c:o)
//!   (½ while either layer is empty): at most half the other weights, as the paper asks, and
//!   less where failed links outnumber heard ones; α = 0. The ratio is taken from the two
//!   layers' label totals: they share one kernel, so their sums are the totals times the same
//!   kernel sum (up to the labels within a kernel's reach of the grid's edge).
//! - `previous`: the earlier GPS + WiFi method the paper compares with: trajectories and
//!   communication logs only, no LRS and no indoor PDR, with the empirical weights.
//! - `logodds`: the standard occupancy-grid update of robotics mapping on the same rays: each
//!   beam adds l_free = ln(0.4/0.6) to the cells it crosses and l_occ = ln(0.7/0.3) to the cell
//!   it ends in, walked trajectories are free, no position-error kernel; a cell is obstacle when
//!   its log-odds is ≥ 0 (never observed counts as obstacle, as in the other methods).

use super::fusion::{IndoorWeightSet, WeightSet};
use super::layers::{Impulses, Layer};
use super::likelihood::LabelRules;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    #[default]
    Adaptive,
    Empirical,
    Previous,
    LogOdds,
}

const L_OCC: f64 = 0.847_297_860_387_203_8; // ln(0.7 / 0.3)
const L_FREE: f64 = 0.405_465_108_108_164_4; // −ln(0.4 / 0.6)

impl Method {
    pub const ALL: [Method; 4] = [Method::Adaptive, Method::Empirical, Method::Previous, Method::LogOdds];

    pub fn name(self) -> &'static str {
        match self {
            Method::Adaptive => "adaptive",
            Method::Empirical => "empirical",
            Method::Previous => "previous",
            Method::LogOdds => "logodds",
        }
    }

    pub fn parse(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s.trim())
    }

    pub fn description(self) -> &'static str {
        match self {
            Method::Adaptive => "the paper's method: weights estimated online, with anti-aliasing",
            Method::Empirical => "fixed weights w = 1 with a smaller w_c:o (Section V-B-2)",
            Method::Previous => "GPS and communication logs only, no LRS (the earlier method)",
            Method::LogOdds => "occupancy-grid log-odds on the same rays",
        }
    }

    pub fn rules(self, max_step_m: f64) -> LabelRules {
        match self {
            Method::Adaptive | Method::Empirical => LabelRules {
                lrs: true,
                obstacle_to_range: true,
                trajectories: true,
                comm: true,
                indoor: true,
                max_step_m,
            },
            Method::Previous => LabelRules {
                lrs: false,
                obstacle_to_range: true,
                trajectories: true,
                comm: true,
                indoor: false,
                max_step_m,
            },
            Method::LogOdds => LabelRules {
                lrs: true,
                obstacle_to_range: false,
                trajectories: true,
                comm: false,
                indoor: true,
                max_step_m,
            },
        }
    }

    /// Labels spread with the Eq. 1 kernel.
    pub fn spreads(self) -> bool {
        self != Method::LogOdds
    }

    pub fn adaptive(self) -> bool {
        self == Method::Adaptive
    }

    pub fn anti_aliasing(self) -> bool {
        matches!(self, Method::Adaptive | Method::Empirical)
    }

    /// The fixed weights of a non-adaptive method for the labels so far.
    pub fn fixed_weights(self, imp: &Impulses) -> (WeightSet, IndoorWeightSet) {
        match self {
            Method::LogOdds => (
                WeightSet { w_po: L_OCC, w_pm: L_FREE, w_co: 0.0, w_cm: 0.0, alpha: 0.0 },
                IndoorWeightSet { w_po: L_OCC, w_pm: L_FREE, alpha: 0.0 },
            ),
            _ => {
                let (co, cm) = (imp.totals[Layer::Co.index()] as f64, imp.totals[Layer::Cm.index()] as f64);
                let w_co = if co > 0.0 && cm > 0.0 { 0.5 * (cm / co).min(1.0) } else { 0.5 };
                let w_po = if self == Method::Previous { 0.0 } else { 1.0 };
                (
                    WeightSet { w_po, w_pm: 1.0, w_co, w_cm: 1.0, alpha: 0.0 },
                    IndoorWeightSet { w_po: 1.0, w_pm: 1.0, alpha: 0.0 },
                )
            }
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // `pad`, so that a width in a format string lines up the names.
        f.pad(self.name())
    }
}
