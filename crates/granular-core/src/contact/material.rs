//! Materials and the per-material-pair parameter table. PFC resolves a contact from the two
//! entities' properties (stiffnesses in series, friction = the smaller of the two); the thesis had
//! to hack the grain-steel friction because of that rule, so here every pair can be overridden.

use super::law::LawKind;
use crate::error::{check_non_negative, check_positive, GranularError, Result};
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// A material: of particles (density used) or of walls (`rigid`, density unused).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Name (unique).
    pub name: String,
    /// Particle density [kg/m^3] (ignored for rigid wall materials).
    pub density: Real,
    /// Contact law.
    pub law: LawKind,
    /// Linear law: normal stiffness of the entity [N/m] (pair: in series).
    pub kn: Real,
    /// Linear law: shear stiffness of the entity [N/m] (pair: in series).
    pub ks: Real,
    /// Hertz-Mindlin: shear modulus G [Pa].
    pub shear_modulus: Real,
    /// Hertz-Mindlin: Poisson's ratio nu.
    pub poisson: Real,
    /// Friction coefficient mu (pair: the smaller of the two unless overridden).
    pub friction: Real,
    /// Normal dashpot as a fraction of critical damping (pair: the mean).
    pub normal_damping: Real,
    /// Shear dashpot as a fraction of critical damping (pair: the mean).
    pub shear_damping: Real,
    /// Rolling-resistance coefficient mu_r (pair: the smaller of the two).
    pub rolling_friction: Real,
    /// A rigid (wall) material: in Hertz pairs the particle's G and nu are used.
    pub rigid: bool,
}

impl Material {
    /// A linear-law material with the given stiffnesses and friction, no dashpots.
    pub fn linear(name: &str, density: Real, kn: Real, ks: Real, friction: Real) -> Self {
        Material {
            name: name.to_string(),
            density,
            law: LawKind::Linear,
            kn,
            ks,
            shear_modulus: 0.0,
            poisson: 0.0,
            friction,
            normal_damping: 0.0,
            shear_damping: 0.0,
            rolling_friction: 0.0,
            rigid: false,
        }
    }

    /// A Hertz-Mindlin material.
    pub fn hertz(
        name: &str,
        density: Real,
        shear_modulus: Real,
        poisson: Real,
        friction: Real,
    ) -> Self {
        Material {
            law: LawKind::HertzMindlin,
            shear_modulus,
            poisson,
            ..Material::linear(name, density, 0.0, 0.0, friction)
        }
    }

    /// Marks the material as a rigid wall material.
    pub fn as_rigid(mut self) -> Self {
        self.rigid = true;
        self
    }

    fn validate(&self) -> Result<()> {
        let p = |field: &str| format!("materials[{}].{}", self.name, field);
        if self.name.is_empty() {
            return Err(GranularError::invalid(
                "materials[].name",
                "\"\"",
                "a non-empty name",
            ));
        }
        if !self.rigid {
            check_positive(&p("density"), self.density)?;
        }
        match self.law {
            LawKind::Linear if self.rigid => {
                // A rigid wall may leave kn = ks = 0: the pair then takes the particle's stiffness.
                check_non_negative(&p("kn"), self.kn)?;
                check_non_negative(&p("ks"), self.ks)?;
            }
            LawKind::Linear => {
                check_positive(&p("kn"), self.kn)?;
                check_positive(&p("ks"), self.ks)?;
            }
            LawKind::HertzMindlin => {
                if !self.rigid {
                    check_positive(&p("shear_modulus"), self.shear_modulus)?;
                    if !(self.poisson.is_finite() && self.poisson >= 0.0 && self.poisson < 0.5) {
                        return Err(GranularError::invalid(
                            p("poisson"),
                            self.poisson,
                            "0 <= nu < 0.5",
                        ));
                    }
                }
            }
        }
        check_non_negative(&p("friction"), self.friction)?;
        check_non_negative(&p("normal_damping"), self.normal_damping)?;
        check_non_negative(&p("shear_damping"), self.shear_damping)?;
        check_non_negative(&p("rolling_friction"), self.rolling_friction)?;
        Ok(())
    }
}

/// An explicit setting for one pair of materials (by name); `None` keeps the mixing rule.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PairOverride {
    /// First material.
    pub a: String,
    /// Second material.
    pub b: String,
    /// Friction coefficient of the pair.
    pub friction: Option<Real>,
    /// Contact normal stiffness of the pair (not in series) [N/m].
    pub kn: Option<Real>,
    /// Contact shear stiffness of the pair [N/m].
    pub ks: Option<Real>,
    /// Normal dashpot ratio.
    pub normal_damping: Option<Real>,
    /// Shear dashpot ratio.
    pub shear_damping: Option<Real>,
    /// Rolling-resistance coefficient.
    pub rolling_friction: Option<Real>,
}

/// Resolved parameters of one material pair: plain data shared by the CPU and GPU kernels.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PairParams {
    /// Contact law.
    pub law: LawKind,
    /// Contact normal stiffness (linear) [N/m].
    pub kn: Real,
    /// Contact shear stiffness (linear) [N/m].
    pub ks: Real,
    /// Shear modulus (Hertz) [Pa].
    pub shear_modulus: Real,
    /// Poisson's ratio (Hertz).
    pub poisson: Real,
    /// Friction coefficient.
    pub friction: Real,
    /// Normal dashpot ratio of critical.
    pub normal_damping: Real,
    /// Shear dashpot ratio of critical.
    pub shear_damping: Real,
    /// Rolling-resistance coefficient.
    pub rolling_friction: Real,
    /// Clip a tensile total normal force (dashpot) to zero (PFC's "no tension" damping mode).
    pub no_tension: bool,
}

/// Materials with their resolved pair table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct MaterialTable {
    /// The materials, indexed by material id.
    pub materials: Vec<Material>,
    /// The overrides the table was built with.
    pub overrides: Vec<PairOverride>,
    /// Row-major n x n table of resolved pair parameters.
    pub pairs: Vec<PairParams>,
    /// Clip tensile dashpot forces for every pair.
    pub no_tension: bool,
}

/// A dashpot ratio of a pair: the particle's on a rigid wall, else the mean.
fn mix_ratio(a: &Material, b: &Material, f: impl Fn(&Material) -> Real) -> Real {
    match (a.rigid, b.rigid) {
        (true, false) => f(b),
        (false, true) => f(a),
        _ => 0.5 * (f(a) + f(b)),
    }
}

fn series(a: Real, b: Real) -> Real {
    if a <= 0.0 || b <= 0.0 {
        a.max(b)
    } else {
        a * b / (a + b)
    }
}

impl MaterialTable {
    /// Builds and validates the table.
    pub fn new(materials: Vec<Material>, overrides: Vec<PairOverride>) -> Result<Self> {
        let mut table = MaterialTable {
            materials,
            overrides,
            pairs: Vec::new(),
            no_tension: false,
        };
        table.resolve()?;
        Ok(table)
    }

    /// Index of a material by name.
    pub fn id(&self, name: &str) -> Result<u32> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| i as u32)
            .ok_or_else(|| GranularError::Unknown {
                what: "material",
                name: name.to_string(),
            })
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }

    /// Whether there are no materials.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    /// The resolved parameters of a pair.
    #[inline(always)]
    pub fn pair(&self, a: u32, b: u32) -> &PairParams {
        &self.pairs[a as usize * self.materials.len() + b as usize]
    }

    /// Re-resolves the pair table (after editing materials or overrides).
    pub fn resolve(&mut self) -> Result<()> {
        for (i, m) in self.materials.iter().enumerate() {
            m.validate()?;
            if self.materials[..i].iter().any(|o| o.name == m.name) {
                return Err(GranularError::invalid(
                    "materials[].name",
                    &m.name,
                    "unique material names",
                ));
            }
        }
        let n = self.materials.len();
        let mut pairs = vec![PairParams::default(); n * n];
        for i in 0..n {
            for j in 0..n {
                pairs[i * n + j] = self.mix(&self.materials[i], &self.materials[j])?;
            }
        }
        for o in &self.overrides {
            let a = self.id(&o.a)? as usize;
            let b = self.id(&o.b)? as usize;
            let name = |f: &str| format!("pairs[{}-{}].{}", o.a, o.b, f);
            for (idx, _) in [(a * n + b, ()), (b * n + a, ())] {
                let p = &mut pairs[idx];
                if let Some(v) = o.friction {
                    check_non_negative(&name("friction"), v)?;
                    p.friction = v;
                }
                if let Some(v) = o.kn {
                    check_positive(&name("kn"), v)?;
                    p.kn = v;
                }
                if let Some(v) = o.ks {
                    check_positive(&name("ks"), v)?;
                    p.ks = v;
                }
                if let Some(v) = o.normal_damping {
                    check_non_negative(&name("normal_damping"), v)?;
                    p.normal_damping = v;
                }
                if let Some(v) = o.shear_damping {
                    check_non_negative(&name("shear_damping"), v)?;
                    p.shear_damping = v;
                }
                if let Some(v) = o.rolling_friction {
                    check_non_negative(&name("rolling_friction"), v)?;
                    p.rolling_friction = v;
                }
            }
        }
        for p in &mut pairs {
            p.no_tension = self.no_tension;
        }
        self.pairs = pairs;
        Ok(())
    }

    fn mix(&self, a: &Material, b: &Material) -> Result<PairParams> {
        let law = if a.rigid {
            b.law
        } else if b.rigid || a.law == b.law {
            a.law
        } else {
            return Err(GranularError::invalid(
                format!("materials[{}].law", b.name),
                b.law.name(),
                format!(
                    "the same law as material '{}' ({}) for particles that touch",
                    a.name,
                    a.law.name()
                ),
            ));
        };
        let (shear_modulus, poisson) = match (a.rigid, b.rigid) {
            (true, false) => (b.shear_modulus, b.poisson),
            (false, true) => (a.shear_modulus, a.poisson),
            _ => (
                0.5 * (a.shear_modulus + b.shear_modulus),
                0.5 * (a.poisson + b.poisson),
            ),
        };
        Ok(PairParams {
            law,
            kn: series(a.kn, b.kn),
            ks: series(a.ks, b.ks),
            shear_modulus,
            poisson,
            friction: a.friction.min(b.friction),
            normal_damping: mix_ratio(a, b, |m| m.normal_damping),
            shear_damping: mix_ratio(a, b, |m| m.shear_damping),
            rolling_friction: a.rolling_friction.min(b.rolling_friction),
            no_tension: false,
        })
    }
}
