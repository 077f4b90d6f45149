//! The collector every check writes to: problems by key path, with the value found and
//! what is allowed, and the common range checks. A leaf of `validate`.

use crate::error::Problem;

/// Collects problems by key path; lines are filled in later from the file's spans.
#[derive(Default)]
pub struct Checker {
    pub problems: Vec<Problem>,
}

impl Checker {
    pub fn fail(
        &mut self,
        key: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) {
        self.problems.push(Problem {
            key: key.into(),
            line: None,
            value: value.into(),
            allowed: allowed.into(),
        });
    }

    /// `lo < value <= hi` when `open_low`, else `lo <= value <= hi`.
    pub fn range(&mut self, key: &str, value: f64, lo: f64, hi: f64, open_low: bool, unit: &str) {
        let low_ok = if open_low { value > lo } else { value >= lo };
        if !(value.is_finite() && low_ok && value <= hi) {
            let bracket = if open_low { "(" } else { "[" };
            self.fail(
                key,
                format!("{value}"),
                format!("must be a number in {bracket}{lo}, {hi}] {unit}"),
            );
        }
    }

    pub fn positive(&mut self, key: &str, value: f64, hi: f64, unit: &str) {
        self.range(key, value, 0.0, hi, true, unit);
    }

    /// One value or six, each in (0, hi]; a bad one is named by its joint.
    pub fn per_joint(&mut self, key: &str, value: &crate::PerJoint, hi: f64, unit: &str) {
        let same = value.0.iter().all(|v| v.to_bits() == value.0[0].to_bits());
        if same {
            self.positive(key, value.0[0], hi, unit);
            return;
        }
        for (j, v) in value.0.iter().enumerate() {
            self.positive(&format!("{key}[{j}] (J{})", j + 1), *v, hi, unit);
        }
    }

    pub fn ordered(&mut self, key: &str, pair: [f64; 2], limit: f64) {
        let ok = pair.iter().all(|v| v.is_finite() && v.abs() <= limit) && pair[0] < pair[1];
        if !ok {
            self.fail(
                key,
                format!("[{}, {}]", pair[0], pair[1]),
                format!("must be [min, max] with min < max, both within ±{limit} m"),
            );
        }
    }

    pub fn count(&mut self, key: &str, value: u32, lo: u32, hi: u32) {
        if !(lo..=hi).contains(&value) {
            self.fail(
                key,
                value.to_string(),
                format!("must be a whole number from {lo} to {hi}"),
            );
        }
    }
}
