//! `granular validate`: every numeric claim of the thesis the project can check (the reference
//! digest, sections 3-6), the value the project measures for it, and whether that value lies
//! within the thesis's stated scatter (or, where the thesis states none, within a tolerance
//! named beside it).
//!
//! The claims come in three kinds, by where their measured value comes from:
//! * [`soil_claims`]: the classical predictions, computed at once by `soil_mech`;
//! * [`lab_claims`]: Table 4.1 and Sec. 4.3, read from the calibration lab's `calibration.json`
//!   under `RESULTS/calibration/<material file stem>/`;
//! * [`run_claims`]: Ch. 5 and 6, read from the run directories of the thesis cases under
//!   `RESULTS/runs/<scenario file stem>/` (`summary.json`, `analysis/`, `series.csv`).
//!
//! A claim whose result is not stored is `missing` (its `measured` null, and the command that
//! makes it named), never `pass`.

pub mod lab_claims;
pub mod report;
pub mod run_claims;
pub mod soil_claims;
pub mod stored;

use serde::Serialize;
use std::path::Path;

/// What the thesis says.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Thesis {
    /// A value.
    Value(f64),
    /// A band `[low, high]`.
    Band([f64; 2]),
}

/// What the thesis says and how a measured value is held against it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Expect {
    /// Within an absolute tolerance (second) of the thesis's value (first), in the claim's unit.
    Near(f64, f64),
    /// Within a relative tolerance (second; 0.25: 25 %) of the thesis's value (first).
    Relative(f64, f64),
    /// At most the thesis's value.
    AtMost(f64),
    /// At least the thesis's value.
    AtLeast(f64),
    /// Inside the thesis's band `[low, high]` (bounds included).
    Band([f64; 2]),
}

impl Expect {
    /// The thesis's value or band.
    pub fn thesis(&self) -> Thesis {
        match *self {
            Expect::Near(v, _)
            | Expect::Relative(v, _)
            | Expect::AtMost(v)
            | Expect::AtLeast(v) => Thesis::Value(v),
            Expect::Band(b) => Thesis::Band(b),
        }
    }

    /// Whether `x` meets it.
    pub fn meets(&self, x: f64) -> bool {
        match *self {
            Expect::Near(v, t) => (x - v).abs() <= t,
            Expect::Relative(v, t) => (x - v).abs() <= t * v.abs(),
            Expect::AtMost(v) => x <= v,
            Expect::AtLeast(v) => x >= v,
            Expect::Band([lo, hi]) => x >= lo && x <= hi,
        }
    }

    /// The check in words, with the claim's `unit` ("1": none).
    fn describe(&self, unit: &str) -> String {
        match *self {
            Expect::Near(_, t) if unit == "1" => format!("within {}", number(t)),
            Expect::Near(_, t) => format!("within {} {unit}", number(t)),
            Expect::Relative(_, t) => format!("within {} %", number(100.0 * t)),
            Expect::AtMost(_) => "at most the thesis's value".into(),
            Expect::AtLeast(_) => "at least the thesis's value".into(),
            Expect::Band(_) => "inside the thesis's band".into(),
        }
    }
}

/// A claim's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// The measured value meets the check.
    Pass,
    /// It does not.
    Fail,
    /// There is no measured value (the result is not stored, or could not be read).
    Missing,
}

/// A claim as the thesis states it, before it is measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// The group it is reported under (e.g. "Table 4.1, corn, simulated").
    pub group: String,
    /// The claim, in words.
    pub claim: String,
    /// Where the thesis states it.
    pub source: &'static str,
    /// The thesis's value or band and the check.
    pub expect: Expect,
    /// Whose tolerance the check is: the thesis's stated scatter, an issue's bar, or the
    /// project's (where the thesis states none).
    pub tolerance_of: &'static str,
    /// The unit of the thesis's and the measured value.
    pub unit: &'static str,
}

/// A measured value and where it came from, or why there is none.
pub type Measured = Result<(f64, String), String>;

/// One claim of `validate.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// The group it is reported under.
    pub group: String,
    /// The claim, in words.
    pub claim: String,
    /// Where the thesis states it.
    pub source: &'static str,
    /// The thesis's value or band.
    pub thesis: Thesis,
    /// The project's value (null when missing).
    pub measured: Option<f64>,
    /// The unit of both.
    pub unit: &'static str,
    /// The check, in words (e.g. "within 1 deg (the bar)").
    pub tolerance: String,
    /// Pass, fail or missing.
    pub status: Status,
    /// Where the measured value came from, or why it is missing and how to make it.
    pub evidence: String,
}

impl Spec {
    /// A claim with the thesis's value and its check.
    pub fn new(
        group: impl Into<String>,
        claim: impl Into<String>,
        source: &'static str,
        expect: Expect,
        unit: &'static str,
    ) -> Spec {
        Spec {
            group: group.into(),
            claim: claim.into(),
            source,
            expect,
            tolerance_of: "the project's: the thesis states none",
            unit,
        }
    }

    /// The same claim with another owner of its tolerance.
    pub fn tolerance_of(mut self, whose: &'static str) -> Spec {
        self.tolerance_of = whose;
        self
    }

    /// The check in words, and whose it is.
    pub fn tolerance(&self) -> String {
        format!(
            "{} ({})",
            self.expect.describe(self.unit),
            self.tolerance_of
        )
    }

    /// The claim judged on its measurement. A value that is not finite is missing, not a pass
    /// or a fail.
    pub fn judge(self, m: Measured) -> Claim {
        let tolerance = self.tolerance();
        let (measured, status, evidence) = match m {
            Ok((x, e)) if x.is_finite() => {
                let s = if self.expect.meets(x) {
                    Status::Pass
                } else {
                    Status::Fail
                };
                (Some(x), s, e)
            }
            Ok((x, e)) => (None, Status::Missing, format!("{e}: the value is {x}")),
            Err(why) => (None, Status::Missing, why),
        };
        Claim {
            group: self.group,
            claim: self.claim,
            source: self.source,
            thesis: self.expect.thesis(),
            measured,
            unit: self.unit,
            tolerance,
            status,
            evidence,
        }
    }
}

/// A number as the report prints it: up to 4 significant digits, no trailing zeros.
pub fn number(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if !(1e-3..1e6).contains(&a) {
        return format!("{x:.3e}");
    }
    let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Where the results are and what the report says about how to make the missing ones.
#[derive(Debug, Clone)]
pub struct Sources<'a> {
    /// The results directory: `calibration/<stem>/calibration.json`, `runs/<case>/`.
    pub results: &'a Path,
    /// Where the thesis's scenarios are (named in the commands for missing runs).
    pub scenarios: &'a Path,
    /// Where the lab material files are.
    pub materials: &'a Path,
}

/// Every claim, in the report's order: the materials (Sec. 3-4), the theories (Sec. 5), the
/// blade and bucket runs (Sec. 6).
pub fn claims(src: &Sources) -> Vec<Claim> {
    let mut all = lab_claims::claims(src);
    all.extend(soil_claims::claims());
    all.extend(run_claims::claims(src));
    all
}

/// How many claims have each status: (pass, fail, missing).
pub fn tally(claims: &[Claim]) -> (usize, usize, usize) {
    let n = |s| claims.iter().filter(|c| c.status == s).count();
    (n(Status::Pass), n(Status::Fail), n(Status::Missing))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(expect: Expect) -> Spec {
        Spec::new("g", "c", "Sec. 5.3", expect, "deg")
    }

    #[test]
    fn checks_hold_a_value_against_the_thesis() {
        let near = Expect::Near(41.0, 3.0);
        assert!(near.meets(44.0) && near.meets(38.0) && !near.meets(44.1));
        let rel = Expect::Relative(2.05e6, 0.25);
        assert!(rel.meets(1.6e6) && !rel.meets(1.5e6));
        let band = Expect::Band([0.3, 0.5]);
        assert!(band.meets(0.3) && band.meets(0.5) && !band.meets(0.29));
        let most = Expect::AtMost(8.1);
        assert!(most.meets(8.1) && !most.meets(8.2));
        let least = Expect::AtLeast(1.0);
        assert!(least.meets(1.0) && !least.meets(0.99));
        assert_eq!(
            spec(near).tolerance(),
            "within 3 deg (the project's: the thesis states none)"
        );
        assert_eq!(band.thesis(), Thesis::Band([0.3, 0.5]));
    }

    #[test]
    fn a_missing_or_non_finite_value_is_never_a_pass() {
        let s = spec(Expect::AtLeast(1.0));
        let c = s.clone().judge(Err("no run".into()));
        assert_eq!((c.status, c.measured), (Status::Missing, None));
        let c = s.clone().judge(Ok((f64::NAN, "x".into())));
        assert_eq!((c.status, c.measured), (Status::Missing, None));
        let c = s.judge(Ok((f64::INFINITY, "x".into())));
        assert_eq!(c.status, Status::Missing);
    }

    #[test]
    fn numbers_print_short() {
        assert_eq!(number(26.4), "26.4");
        assert_eq!(number(2.05e6), "2.050e6");
        assert_eq!(number(0.25), "0.25");
        assert_eq!(number(778.0), "778");
        assert_eq!(number(1.5e-5), "1.500e-5");
    }
}
