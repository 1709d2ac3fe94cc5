//! The bond set: every intact bond with its springs, and the log of the bonds that broke.
//! Installing bonds between steps ([`State::install_bonds`]) is what PFC users do after settling
//! a sample: every pair of pebbles of the chosen materials (of different bodies) within a gap,
//! optionally inside a region, is bonded; strengths may scatter, drawn from a normal
//! distribution by a seeded generator in pair order (the same bonds for any thread count).

use super::law::{
    springs, BondForce, BondModel, BondStrain, BreakMode, ContactBondParams, ParallelBondParams,
};
use crate::contact::LawKind;
use crate::error::{check_finite, check_non_negative, check_positive, GranularError, Result};
use crate::math::{Real, Vec2};
use crate::state::State;
use rand::SeedableRng;
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};

/// One intact bond between pebbles i < j.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// The first pebble (the receiver of the forces below).
    pub i: u32,
    /// The second pebble (> i).
    pub j: u32,
    /// The model and its parameters (this bond's own strengths).
    pub model: BondModel,
    /// What its springs carry.
    pub force: BondForce,
}

impl Bond {
    /// The energy its springs store [J].
    pub fn strain(&self) -> BondStrain {
        let (kn, ks, kb) = self.model.springs();
        springs(&self.force, &self.force, kn, ks, kb)
    }

    /// Whether it is a contact bond (its pair is kept out of the contact list while it holds).
    pub fn is_contact_bond(&self) -> bool {
        matches!(self.model, BondModel::Contact(_))
    }
}

/// A bond that broke.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BondBreak {
    /// Simulated time [s].
    pub time: Real,
    /// The bond's point (the middle of the overlap or gap) [m].
    pub position: Vec2,
    /// How it broke.
    pub mode: BreakMode,
    /// Whether it was a parallel bond (else a contact bond).
    pub parallel: bool,
    /// The stable ids of its two bodies.
    pub bodies: [u64; 2],
    /// The strain energy set free [J].
    pub energy: Real,
}

/// The bonds of a state.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct BondSet {
    /// Intact bonds, in the order they were installed.
    pub bonds: Vec<Bond>,
    /// Every break so far, in time order.
    pub breaks: Vec<BondBreak>,
}

impl BondSet {
    /// Number of intact bonds.
    pub fn len(&self) -> usize {
        self.bonds.len()
    }

    /// Whether there are no intact bonds.
    pub fn is_empty(&self) -> bool {
        self.bonds.is_empty()
    }

    /// The breaks so far in `mode`.
    pub fn broken(&self, mode: BreakMode) -> usize {
        self.breaks.iter().filter(|b| b.mode == mode).count()
    }

    /// The pebble pairs (i, j) of the intact contact bonds, sorted: kept out of the contact
    /// list (the bond is their contact while it holds).
    pub fn contact_bonded_pairs(&self) -> Vec<(u32, u32)> {
        let mut pairs: Vec<(u32, u32)> = self
            .bonds
            .iter()
            .filter(|b| b.is_contact_bond())
            .map(|b| (b.i, b.j))
            .collect();
        pairs.sort_unstable();
        pairs
    }

    /// The energy the intact bonds store [J].
    pub fn strain(&self) -> BondStrain {
        self.bonds
            .iter()
            .fold(BondStrain::default(), |a, b| a + b.strain())
    }

    /// The strain energy of the bonds of the pebbles flagged in `leaving` [J].
    pub(crate) fn strain_of(&self, leaving: &[bool]) -> Real {
        self.bonds
            .iter()
            .filter(|b| leaving[b.i as usize] || leaving[b.j as usize])
            .map(|b| b.strain().total())
            .sum()
    }

    /// Drops the bonds of the pebbles not kept and renumbers the others (`new_pebble`: each old
    /// pebble's new index).
    pub(crate) fn retain_pebbles(&mut self, keep: &[bool], new_pebble: &[u32]) {
        self.bonds
            .retain(|b| keep[b.i as usize] && keep[b.j as usize]);
        self.renumber(new_pebble);
    }

    /// The bonds under new pebble numbers: each bond's receiver stays its lower-numbered
    /// pebble; where the order of a pair turns round, n and t turn round with it, so the
    /// normal and the shear force along t are the same numbers, and the moment on the (new)
    /// receiver changes sign (as for the contacts, `crate::renumber`).
    pub(crate) fn renumber(&mut self, new_pebble: &[u32]) {
        for b in &mut self.bonds {
            let (i, j) = (new_pebble[b.i as usize], new_pebble[b.j as usize]);
            if i < j {
                (b.i, b.j) = (i, j);
            } else {
                (b.i, b.j) = (j, i);
                b.force.moment = -b.force.moment;
            }
        }
    }
}

/// A strength that scatters from bond to bond: a normal distribution of `mean` and `std_dev`,
/// cut at zero (draws below zero are drawn again), or `mean` for every bond when `std_dev` is 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Strength {
    /// Mean.
    pub mean: Real,
    /// Standard deviation.
    pub std_dev: Real,
}

impl Strength {
    /// A strength without scatter.
    pub fn fixed(value: Real) -> Strength {
        Strength {
            mean: value,
            std_dev: 0.0,
        }
    }

    fn check(&self, key: &str) -> Result<()> {
        check_positive(&format!("{key}.mean"), self.mean)?;
        check_non_negative(&format!("{key}.std_dev"), self.std_dev)
    }

    fn draw(&self, rng: &mut rand_chacha::ChaCha8Rng) -> Real {
        if self.std_dev == 0.0 {
            return self.mean;
        }
        let normal = rand_distr::Normal::new(self.mean, self.std_dev).expect("checked std_dev");
        loop {
            let x = normal.sample(rng);
            if x > 0.0 {
                return x;
            }
        }
    }
}

/// The bond to install, with its strengths' distributions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum BondSpec {
    /// A contact bond; its stiffnesses are the pair's linear kn and ks.
    Contact {
        /// Tensile strength [N].
        normal_strength: Strength,
        /// Shear strength [N].
        shear_strength: Strength,
    },
    /// A linear parallel bond.
    Parallel {
        /// lambda: Rb = lambda min(Ri, Rj).
        radius_multiplier: Real,
        /// Its stiffness.
        stiffness: BondStiffness,
        /// Tensile strength sigma_c [Pa].
        tensile_strength: Strength,
        /// Cohesion c_b [Pa].
        cohesion: Strength,
        /// Friction angle phi_b [rad].
        friction_angle: Real,
        /// Moment contribution beta.
        moment_contribution: Real,
    },
}

/// A parallel bond's stiffness: per area, or from a modulus as PFC's `pb_deformability`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum BondStiffness {
    /// kn_b and ks_b [Pa/m].
    PerArea {
        /// Normal stiffness per area.
        kn: Real,
        /// Shear stiffness per area.
        ks: Real,
    },
    /// kn_b = E_b / (Ri + Rj), ks_b = kn_b / kappa.
    Modulus {
        /// The bond's modulus E_b [Pa].
        modulus: Real,
        /// kappa = kn_b / ks_b.
        stiffness_ratio: Real,
    },
}

impl BondStiffness {
    /// (kn_b, ks_b) of a bond between disks of radii ri and rj [Pa/m].
    pub fn of(&self, ri: Real, rj: Real) -> (Real, Real) {
        match *self {
            BondStiffness::PerArea { kn, ks } => (kn, ks),
            BondStiffness::Modulus {
                modulus,
                stiffness_ratio,
            } => {
                let kn = modulus / (ri + rj);
                (kn, kn / stiffness_ratio)
            }
        }
    }
}

impl BondSpec {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            BondSpec::Contact {
                normal_strength,
                shear_strength,
            } => {
                normal_strength.check("normal_strength")?;
                shear_strength.check("shear_strength")
            }
            BondSpec::Parallel {
                radius_multiplier,
                stiffness,
                tensile_strength,
                cohesion,
                friction_angle,
                moment_contribution,
            } => {
                check_positive("radius_multiplier", *radius_multiplier)?;
                match *stiffness {
                    BondStiffness::PerArea { kn, ks } => {
                        check_positive("kn", kn)?;
                        check_non_negative("ks", ks)?;
                    }
                    BondStiffness::Modulus {
                        modulus,
                        stiffness_ratio,
                    } => {
                        check_positive("modulus", modulus)?;
                        check_positive("stiffness_ratio", stiffness_ratio)?;
                    }
                }
                tensile_strength.check("tensile_strength")?;
                cohesion.check("cohesion")?;
                check_finite("friction_angle", *friction_angle)?;
                if !(0.0..std::f64::consts::FRAC_PI_2).contains(friction_angle) {
                    return Err(GranularError::invalid(
                        "friction_angle",
                        friction_angle.to_degrees(),
                        "0 <= phi_b < 90 deg",
                    ));
                }
                if !(0.0..=1.0).contains(moment_contribution) {
                    return Err(GranularError::invalid(
                        "moment_contribution",
                        moment_contribution,
                        "0 <= beta <= 1",
                    ));
                }
                Ok(())
            }
        }
    }
}

/// Which pairs [`State::install_bonds`] bonds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BondSelection {
    /// Only pairs of these two materials (either order); any when `None`.
    pub materials: Option<[u32; 2]>,
    /// Largest gap between the disks' surfaces [m] (0: touching only).
    pub gap: Real,
    /// Only pairs with both centres in this rectangle (lower left, upper right) [m].
    pub region: Option<[Vec2; 2]>,
}

impl State {
    /// Bonds every pair of pebbles of different bodies that `selection` picks and that is not
    /// bonded yet; strengths drawn with `seed`, pair by pair in pebble order. A contact bond
    /// takes over its pair's contact (the pair's linear kn and ks, its shear force); a parallel
    /// bond starts unloaded beside it. Returns the number of bonds installed. Call between steps;
    /// the time step is estimated again, or a fixed one checked (an error where the bonds make
    /// it unstable).
    pub fn install_bonds(
        &mut self,
        spec: &BondSpec,
        selection: &BondSelection,
        seed: u64,
    ) -> Result<usize> {
        spec.validate()?;
        check_non_negative("gap", selection.gap)?;
        if matches!(spec, BondSpec::Contact { .. }) && selection.gap > 0.0 {
            // A contact bond at a gap would pull its pebbles together at once (kn U < 0).
            return Err(GranularError::invalid(
                "gap",
                selection.gap,
                "0 for contact bonds (they bond touching pairs; a parallel bond may span a gap)",
            ));
        }
        self.materials.resolve()?;
        let thickness = self.params.mass_model.thickness();
        let p = &self.particles.pebbles;
        let n = p.len();
        let wanted = |a: u32, b: u32| match selection.materials {
            None => true,
            Some([x, y]) => (a, b) == (x, y) || (a, b) == (y, x),
        };
        let inside = |x: Vec2| match selection.region {
            None => true,
            Some([lo, hi]) => x.x >= lo.x && x.x <= hi.x && x.y >= lo.y && x.y <= hi.y,
        };
        // Sweep and prune along x: the candidates of i are the pebbles after it in x order
        // within the largest reach.
        let r_max = p.radius.iter().copied().fold(0.0, Real::max);
        // (With a margin for the rounding of the x differences: the gap test decides.)
        let reach = (2.0 * r_max + selection.gap) * (1.0 + 1e-9);
        let mut by_x: Vec<u32> = (0..n as u32).collect();
        by_x.sort_by(|&a, &b| p.pos[a as usize].x.total_cmp(&p.pos[b as usize].x));
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (k, &a) in by_x.iter().enumerate() {
            let a = a as usize;
            for &b in &by_x[k + 1..] {
                let b = b as usize;
                if p.pos[b].x - p.pos[a].x > reach {
                    break;
                }
                let gap = (p.pos[a] - p.pos[b]).norm() - p.radius[a] - p.radius[b];
                if p.body[a] != p.body[b]
                    && gap <= selection.gap
                    && wanted(p.material[a], p.material[b])
                    && inside(p.pos[a])
                    && inside(p.pos[b])
                {
                    pairs.push((a.min(b) as u32, a.max(b) as u32));
                }
            }
        }
        pairs.sort_unstable();
        let mut bonded: Vec<(u32, u32)> = self
            .contacts
            .bonds
            .bonds
            .iter()
            .map(|b| (b.i, b.j))
            .collect();
        bonded.sort_unstable();
        pairs.retain(|pair| bonded.binary_search(pair).is_err());

        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut added = Vec::with_capacity(pairs.len());
        for &(i, j) in &pairs {
            let (iu, ju) = (i as usize, j as usize);
            let model = match spec {
                BondSpec::Contact {
                    normal_strength,
                    shear_strength,
                } => {
                    let pair = self.materials.pair(p.material[iu], p.material[ju]);
                    if pair.law != LawKind::Linear {
                        return Err(GranularError::invalid(
                            "bond",
                            "contact",
                            format!(
                                "pairs of the linear law (PFC's contact bond); materials {} and {} have {}",
                                self.materials.materials[p.material[iu] as usize].name,
                                self.materials.materials[p.material[ju] as usize].name,
                                pair.law.name()
                            ),
                        ));
                    }
                    BondModel::Contact(ContactBondParams {
                        kn: pair.kn,
                        ks: pair.ks,
                        normal_strength: normal_strength.draw(&mut rng),
                        shear_strength: shear_strength.draw(&mut rng),
                    })
                }
                BondSpec::Parallel {
                    radius_multiplier,
                    stiffness,
                    tensile_strength,
                    cohesion,
                    friction_angle,
                    moment_contribution,
                } => BondModel::Parallel({
                    let (kn, ks) = stiffness.of(p.radius[iu], p.radius[ju]);
                    ParallelBondParams {
                        kn,
                        ks,
                        radius: radius_multiplier * p.radius[iu].min(p.radius[ju]),
                        thickness,
                        tensile_strength: tensile_strength.draw(&mut rng),
                        cohesion: cohesion.draw(&mut rng),
                        friction_angle: *friction_angle,
                        moment_contribution: *moment_contribution,
                    }
                }),
            };
            let mut force = BondForce::default();
            if let BondModel::Contact(c) = &model {
                // The contact's springs go on in the bond: its normal force (kn U, at a gap 0:
                // a contact bond bonds touching pairs, below) and its shear force.
                let overlap = p.radius[iu] + p.radius[ju] - (p.pos[iu] - p.pos[ju]).norm();
                force.normal = c.kn * overlap.max(0.0);
                force.shear = self.contact_shear_force(i, j);
            }
            added.push(Bond { i, j, model, force });
        }
        let count = added.len();
        let contact_bonds = added.iter().any(|b| b.is_contact_bond());
        let before = self.contacts.bonds.len();
        self.contacts.bonds.bonds.extend(added);
        if count > 0 {
            // The bonds stiffen the bodies: the step is estimated again (or a fixed one
            // checked: where the bonds make it unstable, an error and no bonds installed).
            match crate::pipeline::first_time_step(self) {
                Ok(dt) => self.dt = dt,
                Err(e) => {
                    self.contacts.bonds.bonds.truncate(before);
                    return Err(e);
                }
            }
        }
        if contact_bonds {
            // Their pairs leave the contact list at the next step.
            self.contacts.stale = true;
        }
        Ok(count)
    }

    /// The elastic shear force of the contact (i, j), i < j, in the contact list (0 if none).
    fn contact_shear_force(&self, i: u32, j: u32) -> Real {
        let pairs = &self.contacts.pairs;
        if (i as usize) + 1 >= pairs.start.len() {
            return 0.0;
        }
        pairs
            .row(i as usize)
            .find(|&s| pairs.slots[s].other == j)
            .map_or(0.0, |s| pairs.slots[s].history.shear_force)
    }
}
