//! The blade-force predictions of `granular soil METHOD` as one function, [`predict`], that the
//! command-line tool prints and the Python package (`granular.soil`) returns: the same numbers
//! through both by construction. Each model is `soil_mech`'s; this module only picks the
//! variant the tool reports (Perumpral and Coulomb with the inertial term, the method of
//! characteristics with its default options) and gathers each model's extra results.

use serde_json::{json, Map, Value};
use soil_mech::{
    bohatier_nouguier, characteristics_with, coulomb_with_inertia, perumpral_with_inertia,
    BladeForce, CharOptions, SoilError, SoilParams,
};

/// The widest rake angle any model takes [deg]; each model checks its own range again.
pub const ALPHA_MAX_DEG: f64 = 180.0;

/// A blade-force model of `granular soil`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// Rankine's passive pressure (vertical smooth wall, extended to rake and friction).
    Rankine,
    /// Coulomb's plane wedge.
    Coulomb,
    /// Perumpral's wedge with side wedges and the inertial term.
    Perumpral,
    /// Ohde's log-spiral.
    Logspiral,
    /// Sokolovski's method of characteristics.
    Characteristics,
    /// Coulomb's wedge with the inertial term, and Bohatier and Nouguier's split for a vertical
    /// blade in cohesionless material without surcharge.
    Dynamic,
}

/// The model names, in words.
pub const MODELS: &str = "rankine, coulomb, perumpral, logspiral, characteristics or dynamic";

impl Model {
    /// Every model.
    pub const ALL: [Model; 6] = [
        Model::Rankine,
        Model::Coulomb,
        Model::Perumpral,
        Model::Logspiral,
        Model::Characteristics,
        Model::Dynamic,
    ];

    /// A model by its command name.
    pub fn from_name(name: &str) -> Option<Model> {
        Model::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The command name.
    pub fn name(self) -> &'static str {
        match self {
            Model::Rankine => "rankine",
            Model::Coulomb => "coulomb",
            Model::Perumpral => "perumpral",
            Model::Logspiral => "logspiral",
            Model::Characteristics => "characteristics",
            Model::Dynamic => "dynamic",
        }
    }
}

/// A model's prediction: the blade force and what else the model reports.
#[derive(Debug, Clone)]
pub struct Prediction {
    /// The force of the blade on the material.
    pub force: BladeForce,
    /// The model's own results (e.g. `inertial_force`, `regime`, `spiral_centre`).
    pub extra: Map<String, Value>,
    /// A remark the user should read beside the numbers (the log-spiral's plane limit).
    pub note: Option<String>,
}

impl Prediction {
    /// The force's fields and the extra results as one JSON object (`granular soil --json`).
    pub fn to_json(&self) -> Value {
        let mut v = serde_json::to_value(&self.force).unwrap_or(Value::Null);
        if let Value::Object(m) = &mut v {
            m.extend(self.extra.clone());
        }
        v
    }
}

/// The prediction of `model` for `p`. Every parameter is checked first (the widest rake
/// range), then by the model for its own range.
pub fn predict(model: Model, p: &SoilParams) -> Result<Prediction, SoilError> {
    p.validate(ALPHA_MAX_DEG)?;
    let mut extra = Map::new();
    let mut note = None;
    let force = match model {
        Model::Rankine => soil_mech::rankine(p)?,
        Model::Coulomb => soil_mech::coulomb(p)?.force,
        Model::Perumpral => {
            let s = perumpral_with_inertia(p)?;
            extra.insert("inertial_force".into(), json!(s.inertial_force));
            s.force
        }
        Model::Logspiral => {
            let s = soil_mech::logspiral(p)?;
            extra.insert("spiral_centre".into(), json!(s.centre));
            extra.insert("r0".into(), json!(s.r0));
            extra.insert("theta1_deg".into(), json!(s.theta1.to_degrees()));
            extra.insert("plane_limit".into(), json!(s.plane_limit));
            // The degenerate minimum was printed as any other (issue 17).
            if s.plane_limit {
                note = Some(format!(
                    "the log-spiral degenerated to a plane at alpha = {} deg (sweep {:.3} deg, \
                     radius {:.0} m): the force is the method's plane-rupture limit, not a \
                     spiral; the spiral applies to steeper blades",
                    p.alpha_deg,
                    s.theta1.to_degrees(),
                    s.r0
                ));
            }
            s.force
        }
        Model::Characteristics => {
            let s = characteristics_with(p, &CharOptions::default())?;
            extra.insert("regime".into(), json!(s.regime));
            extra.insert("theta_blade_deg".into(), json!(s.theta_blade_deg));
            extra.insert("aux_surcharge".into(), json!(s.aux_surcharge));
            s.force
        }
        Model::Dynamic => {
            let s = coulomb_with_inertia(p)?;
            extra.insert("inertial_force".into(), json!(s.inertial_force));
            if (p.alpha_deg - 90.0).abs() < 1e-9
                && p.cohesion == 0.0
                && p.adhesion == 0.0
                && p.surcharge == 0.0
            {
                let bn = bohatier_nouguier(p)?;
                extra.insert("bn_static".into(), json!(bn.static_part));
                extra.insert("bn_dynamic".into(), json!(bn.dynamic_part));
                extra.insert("bn_total".into(), json!(bn.total));
                extra.insert("eps".into(), json!(bn.eps));
                extra.insert("regime".into(), json!(format!("{:?}", bn.regime)));
            }
            s.force
        }
    };
    Ok(Prediction { force, extra, note })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_is_found_by_its_name() {
        for m in Model::ALL {
            assert_eq!(Model::from_name(m.name()), Some(m));
            assert!(MODELS.contains(m.name()));
        }
        assert_eq!(Model::from_name("ohde"), None);
    }

    #[test]
    fn rankine_for_a_smooth_vertical_wall_is_the_passive_pressure() {
        // Kp = (1 + sin phi) / (1 - sin phi); F = Kp gamma h^2 B / 2 (Rankine 1857).
        let p = SoilParams {
            delta_deg: 0.0,
            ..SoilParams::default()
        };
        let got = predict(Model::Rankine, &p).unwrap();
        let s = p.phi_deg.to_radians().sin();
        let kp = (1.0 + s) / (1.0 - s);
        let want = 0.5 * kp * p.density * p.gravity * p.depth * p.depth * p.width;
        assert!(
            (got.force.fx - want).abs() < 1e-9 * want,
            "{} vs {want}",
            got.force.fx
        );
        // The JSON keys are the CLI's (`granular soil --json`).
        assert_eq!(got.to_json()["Fx"].as_f64(), Some(got.force.fx));
    }

    #[test]
    fn a_bad_parameter_is_refused_before_any_model_runs() {
        let p = SoilParams {
            phi_deg: f64::NAN,
            ..SoilParams::default()
        };
        for m in Model::ALL {
            assert!(predict(m, &p).is_err(), "{}", m.name());
        }
    }
}
