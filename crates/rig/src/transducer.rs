//! Virtual force transducers (Sec. 3.4, Eqs. 3.1-3.17 and 3.30): strain-gauge Wheatstone bridges on
//! the square tube between the trolley and the tool, gauges on the trolley arms, the dead-weight
//! calibration, the bridge amplifier (gain, first-order low-pass), seeded gauge noise, and the
//! reconstruction of Fn, Fs, M, Fx, Fy and the application height a (b = a/H).
//!
//! Geometry: the tube axis runs along the face direction `s` of the tool (up the blade face; for
//! the bucket's vertical arm alpha = 90 deg, so Fn = Fx and Fs = Fy), at a distance L2 behind the
//! face. Axial positions z are measured along the axis from the blade's bottom edge; the moment
//! section is at z = l_o, the transducer point O. With the load (F, M about O) of the tool on the
//! material, Fn = F.n, Fs = F.s, the bending moment at section z is
//! `M(z) = M + (z - l_o) Fn` (Eq. 3.11: M = Fn L1 + Fs L2, L1 = l_o - a), the axial force is Fs.
//! Gauge strains: bending `M(z) / (E Z)` on the `+` face (minus on the `-` face), axial
//! `Fs / (E A)`, transverse `-nu` times the axial gauge's strain. Bridges
//! (Vout/Vin = (Ks/4)(e1 - e2 + e3 - e4), Eq. 3.1):
//! * moment, half bridge at O, gauges on opposite faces, two completion resistors:
//!   Vout/Vin = Ks M / (2 E Z) (Eq. 3.5), insensitive to the axial force;
//! * shear (axial) force, Poisson full bridge: Vout/Vin = (Ks/2) (1 + nu) Fs / (E A) (Eq. 3.8),
//!   insensitive to bending;
//! * normal force, two gauge pairs L4 apart: Vout/Vin = Ks Fn L4 / (2 E Z) (Eq. 3.10), independent
//!   of the line of action and of Fs;
//! * draft (second method), full bridge on the two trolley arms, each carrying Fx / 2 at a lever
//!   l_arm: Vout/Vin = Ks M_arm / (E Z_arm), M_arm = Fx l_arm / 2 (Eq. 3.15-3.16); the bearing
//!   friction of the trolley adds to the arm force and is removed by zeroing while running empty.
//!
//! The amplifier gain of each channel is set so that the dead-weight calibration reproduces the
//! nominal constants (the thesis's Eq. 3.30: Fx = 100.998 Vout, M = 100.456 Vout,
//! Fs = 99.857 Vout; Fn, which the thesis found non-linear and did not use, gets 100 N/V).

use crate::error::{positive, Result, RigError};
use granular_core::math::{Real, Vec2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Output of a Wheatstone bridge per volt of excitation, Eq. 3.1: (Ks/4)(e1 - e2 + e3 - e4).
pub fn wheatstone(gauge_factor: Real, e: [Real; 4]) -> Real {
    0.25 * gauge_factor * (e[0] - e[1] + e[2] - e[3])
}

/// Elastic section of a member carrying gauges.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Section {
    /// Young's modulus E [Pa].
    pub young: Real,
    /// Section modulus Z in the bending direction [m^3].
    pub section_modulus: Real,
    /// Cross-section area A [m^2].
    pub area: Real,
    /// Poisson's ratio nu.
    pub poisson: Real,
}

impl Section {
    /// A steel square tube of outer side `b` and wall `t` [m] (E = 200 GPa, nu = 0.3).
    pub fn steel_square_tube(b: Real, t: Real) -> Section {
        let bi = b - 2.0 * t;
        let i = (b.powi(4) - bi.powi(4)) / 12.0;
        Section {
            young: 200e9,
            section_modulus: i / (0.5 * b),
            area: b * b - bi * bi,
            poisson: 0.3,
        }
    }
}

/// Calibration constants: load per amplifier volt, as in Eq. 3.30.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Calibration {
    /// Draft Fx [N/V] (trolley arms).
    pub draft: Real,
    /// Moment M [N m / V].
    pub moment: Real,
    /// Shear (axial) force Fs [N/V].
    pub shear: Real,
    /// Normal force Fn [N/V].
    pub normal: Real,
}

impl Calibration {
    /// The thesis's constants (Eq. 3.30); Fn (not given) 100 N/V.
    pub fn thesis() -> Calibration {
        Calibration {
            draft: 100.998,
            moment: 100.456,
            shear: 99.857,
            normal: 100.0,
        }
    }
}

/// Which bridges give the normal force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// First method: Fn from the normal-force bridge on the tube.
    First,
    /// Second method: Fx from the trolley arms, Fn = (Fx + Fs cos alpha) / sin alpha (Eq. 3.17 with
    /// Fs measured up the face).
    Second,
}

/// Gaussian noise added to every gauge's strain, independently per gauge and sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GaugeNoise {
    /// Standard deviation of the strain noise [-].
    pub strain_std: Real,
    /// Random seed.
    pub seed: u64,
}

/// The transducer.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Transducer {
    /// Angle alpha of the tube axis / blade face from the horizontal [rad].
    pub alpha: Real,
    /// Blade height H [m] for b = a / H (None for the bucket).
    pub blade_height: Option<Real>,
    /// Axial distance from the bottom edge to the moment section O [m].
    pub l_o: Real,
    /// L2: distance of the axis behind the face [m].
    pub l2: Real,
    /// L4: distance between the normal-force gauge pairs [m].
    pub l4: Real,
    /// Distance from O down to the upper normal-force gauge pair [m].
    pub normal_gauge_offset: Real,
    /// The tube.
    pub tube: Section,
    /// One trolley arm.
    pub arm: Section,
    /// Lever of the draft force on each trolley arm at its gauges [m].
    pub arm_lever: Real,
    /// Strain gauge factor Ks.
    pub gauge_factor: Real,
    /// Bridge excitation Vin [V].
    pub excitation: Real,
    /// Nominal calibration: sets the amplifier gains.
    pub nominal: Calibration,
    /// Bearing friction of the trolley [N] (adds to the arm force; cancelled by zeroing).
    pub bearing_friction: Real,
    /// Gauge noise (none by default).
    pub noise: Option<GaugeNoise>,
    /// Amplifier low-pass time constant [s] (none by default).
    pub filter_time_constant: Option<Real>,
}

/// A load of the tool on the material: force and moment about O.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ToolLoad {
    /// Force [N].
    pub force: Vec2,
    /// Moment about O, counter-clockwise positive [N m].
    pub moment: Real,
}

impl ToolLoad {
    /// The load of a wall body built by [`crate::geometry::add_blade`] or
    /// [`crate::geometry::add_bucket`] (reference point at O): its force on the material and its
    /// moment about O this step.
    pub fn of_body(walls: &granular_core::wall::WallSet, body: u32) -> ToolLoad {
        let b = &walls.bodies[body as usize];
        ToolLoad {
            force: b.force,
            moment: b.moment,
        }
    }
}

/// Amplifier outputs of the four channels [V].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Readings {
    /// Draft (trolley arms).
    pub draft: Real,
    /// Moment.
    pub moment: Real,
    /// Shear (axial) force.
    pub shear: Real,
    /// Normal force.
    pub normal: Real,
}

impl Readings {
    fn map2(self, o: Readings, f: impl Fn(Real, Real) -> Real) -> Readings {
        Readings {
            draft: f(self.draft, o.draft),
            moment: f(self.moment, o.moment),
            shear: f(self.shear, o.shear),
            normal: f(self.normal, o.normal),
        }
    }
}

/// Loads reconstructed from readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reconstructed {
    /// Fn [N].
    pub normal: Real,
    /// Fs [N] (up the face).
    pub shear: Real,
    /// M about O [N m].
    pub moment: Real,
    /// Force (Fx, Fy) [N].
    pub force: Vec2,
    /// a: distance along the face from the bottom edge to the application point [m] (None if
    /// Fn = 0).
    pub application_distance: Option<Real>,
    /// b = a / H (blades only).
    pub b: Option<Real>,
}

/// The four gauge strains of each bridge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaugeStrains {
    /// Draft bridge (trolley arms).
    pub draft: [Real; 4],
    /// Moment half bridge (gauges 3, 4 are completion resistors: zero).
    pub moment: [Real; 4],
    /// Poisson bridge.
    pub shear: [Real; 4],
    /// Normal-force bridge.
    pub normal: [Real; 4],
}

impl Transducer {
    /// A blade transducer for the blade geometry (tube 25 x 25 x 1.6 mm steel, L4 = 50 mm, arms
    /// 20 x 20 x 2 mm with a 100 mm lever, Ks = 2.0, Vin = 5 V, thesis calibration; assumed values,
    /// the thesis gives none).
    pub fn for_blade(g: &crate::geometry::BladeGeometry) -> Transducer {
        Transducer {
            alpha: g.alpha,
            blade_height: Some(g.height),
            l_o: g.l_o,
            l2: g.l2,
            ..Self::for_bucket()
        }
    }

    /// A bucket transducer: the arm is vertical (alpha = 90 deg: Fn = Fx, Fs = Fy), M about O.
    pub fn for_bucket() -> Transducer {
        Transducer {
            alpha: std::f64::consts::FRAC_PI_2,
            blade_height: None,
            l_o: 0.0,
            l2: 0.0,
            l4: 0.05,
            normal_gauge_offset: 0.02,
            tube: Section::steel_square_tube(0.025, 0.0016),
            arm: Section::steel_square_tube(0.02, 0.002),
            arm_lever: 0.1,
            gauge_factor: 2.0,
            excitation: 5.0,
            nominal: Calibration::thesis(),
            bearing_friction: 0.0,
            noise: None,
            filter_time_constant: None,
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        for (n, v) in [
            ("transducer.l4", self.l4),
            ("transducer.arm_lever", self.arm_lever),
            ("transducer.gauge_factor", self.gauge_factor),
            ("transducer.excitation", self.excitation),
            ("transducer.tube.young", self.tube.young),
            ("transducer.tube.section_modulus", self.tube.section_modulus),
            ("transducer.tube.area", self.tube.area),
            ("transducer.arm.young", self.arm.young),
            ("transducer.arm.section_modulus", self.arm.section_modulus),
            ("transducer.nominal.draft", self.nominal.draft),
            ("transducer.nominal.moment", self.nominal.moment),
            ("transducer.nominal.shear", self.nominal.shear),
            ("transducer.nominal.normal", self.nominal.normal),
        ] {
            positive(n, v)?;
        }
        if !(self.alpha > 0.0 && self.alpha < std::f64::consts::PI) {
            return Err(RigError::invalid(
                "transducer.alpha",
                self.alpha,
                "0 < alpha < pi",
            ));
        }
        if let Some(t) = self.filter_time_constant {
            positive("transducer.filter_time_constant", t)?;
        }
        if let Some(n) = self.noise {
            if !(n.strain_std >= 0.0 && n.strain_std.is_finite()) {
                return Err(RigError::invalid(
                    "transducer.noise.strain_std",
                    n.strain_std,
                    ">= 0",
                ));
            }
        }
        Ok(())
    }

    /// Unit vector up the face.
    pub fn s(&self) -> Vec2 {
        Vec2::new(-self.alpha.cos(), self.alpha.sin())
    }
    /// Unit front normal.
    pub fn n(&self) -> Vec2 {
        Vec2::new(self.alpha.sin(), self.alpha.cos())
    }

    /// Bridge sensitivities Vout/Vin per unit load (draft, moment, shear, normal), Eqs. 3.15,
    /// 3.5, 3.8, 3.10.
    pub fn sensitivities(&self) -> [Real; 4] {
        let ks = self.gauge_factor;
        let (e, z, a, nu) = (
            self.tube.young,
            self.tube.section_modulus,
            self.tube.area,
            self.tube.poisson,
        );
        [
            ks * 0.5 * self.arm_lever / (self.arm.young * self.arm.section_modulus),
            ks / (2.0 * e * z),
            0.5 * ks * (1.0 + nu) / (e * a),
            ks * self.l4 / (2.0 * e * z),
        ]
    }

    /// Amplifier gains (reading = gain x Vout, dimensionless), set so that
    /// load = nominal constant x reading.
    pub fn gains(&self) -> [Real; 4] {
        let s = self.sensitivities();
        let c = [
            self.nominal.draft,
            self.nominal.moment,
            self.nominal.shear,
            self.nominal.normal,
        ];
        std::array::from_fn(|k| 1.0 / (c[k] * self.excitation * s[k]))
    }

    /// Gauge strains under a load; `trolley_speed_sign` gives the direction of the bearing
    /// friction (0 for none).
    pub fn strains(&self, load: &ToolLoad, trolley_speed_sign: Real) -> GaugeStrains {
        let fnn = load.force.dot(&self.n());
        let fs = load.force.dot(&self.s());
        let (e, z) = (self.tube.young, self.tube.section_modulus);
        let nu = self.tube.poisson;
        let axial = fs / (e * self.tube.area);
        // Bending moment at axial position z (relative: dz = z - l_o).
        let bend = |dz: Real| (load.moment + dz * fnn) / (e * z);
        let b_o = bend(0.0);
        let b_u = bend(-self.normal_gauge_offset);
        let b_l = bend(-self.normal_gauge_offset - self.l4);
        let b_s = bend(-0.5 * self.normal_gauge_offset);
        let arm_force = load.force.x + self.bearing_friction * trolley_speed_sign;
        let et = 0.5 * arm_force * self.arm_lever / (self.arm.young * self.arm.section_modulus);
        GaugeStrains {
            draft: [et, -et, et, -et],
            moment: [axial + b_o, axial - b_o, 0.0, 0.0],
            shear: [
                axial + b_s,
                -nu * (axial + b_s),
                axial - b_s,
                -nu * (axial - b_s),
            ],
            normal: [axial + b_u, axial + b_l, axial - b_l, axial - b_u],
        }
    }

    /// Noise-free amplifier readings of a load.
    pub fn readings(&self, load: &ToolLoad, trolley_speed_sign: Real) -> Readings {
        self.readings_of(&self.strains(load, trolley_speed_sign))
    }

    fn readings_of(&self, e: &GaugeStrains) -> Readings {
        let g = self.gains();
        let ks = self.gauge_factor;
        let v = self.excitation;
        Readings {
            draft: g[0] * v * wheatstone(ks, e.draft),
            moment: g[1] * v * wheatstone(ks, e.moment),
            shear: g[2] * v * wheatstone(ks, e.shear),
            normal: g[3] * v * wheatstone(ks, e.normal),
        }
    }

    fn noisy(&self, load: &ToolLoad, sign: Real, rng: &mut Option<(ChaCha8Rng, Real)>) -> Readings {
        let mut e = self.strains(load, sign);
        if let Some((rng, std)) = rng {
            for bridge in [&mut e.draft, &mut e.shear, &mut e.normal] {
                for x in bridge.iter_mut() {
                    *x += *std * standard_normal(rng);
                }
            }
            // The half bridge's completion resistors carry no gauge noise.
            for x in e.moment.iter_mut().take(2) {
                *x += *std * standard_normal(rng);
            }
        }
        self.readings_of(&e)
    }

    fn rng(&self, stream: u64) -> Option<(ChaCha8Rng, Real)> {
        self.noise.map(|n| {
            let mut r = ChaCha8Rng::seed_from_u64(n.seed);
            r.set_stream(stream);
            (r, n.strain_std)
        })
    }

    /// The zero offsets: the noise-free readings while the trolley runs empty at the sign of
    /// `trolley_speed_sign` (the bridge is zeroed there).
    pub fn zero_offsets(&self, trolley_speed_sign: Real) -> Readings {
        self.readings(&ToolLoad::default(), trolley_speed_sign)
    }

    /// Records a time series of loads `(t, load, trolley speed sign)`: gauge noise (seeded,
    /// reproducible), bridges, amplifier gain, zeroing (while running empty) and the amplifier's
    /// first-order low-pass (held input between samples; the filter starts settled on the first
    /// sample).
    pub fn record(&self, samples: &[(Real, ToolLoad, Real)]) -> Result<Vec<Readings>> {
        self.validate()?;
        let mut rng = self.rng(0);
        let mut out = Vec::with_capacity(samples.len());
        let mut prev: Option<(Real, Readings)> = None;
        for (t, load, sign) in samples {
            let raw = self
                .noisy(load, *sign, &mut rng)
                .map2(self.zero_offsets(*sign), |a, b| a - b);
            let y = match (prev, self.filter_time_constant) {
                (Some((t0, y0)), Some(tau)) => {
                    let k = (-(t - t0) / tau).exp();
                    raw.map2(y0, |x, y| x + (y - x) * k)
                }
                _ => raw,
            };
            prev = Some((*t, y));
            out.push(y);
        }
        Ok(out)
    }

    /// Dead-weight calibration: `steps` loads from 0 to `max` on each channel (a pure moment for
    /// M; a force along the face through the section for Fs; a force along n at O for Fn; a draft
    /// force for Fx), read with the transducer's noise (stream 1), and the least-squares slope of
    /// load over reading through the origin.
    pub fn calibrate(&self, max: [Real; 4], steps: usize) -> Result<Calibration> {
        self.validate()?;
        let mut rng = self.rng(1);
        let mut fit = |chan: usize, load_of: &dyn Fn(Real) -> ToolLoad| {
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for k in 1..=steps.max(1) {
                let q = max[chan] * k as Real / steps.max(1) as Real;
                let r = self.noisy(&load_of(q), 0.0, &mut rng);
                let v = [r.draft, r.moment, r.shear, r.normal][chan];
                sxy += v * q;
                sxx += v * v;
            }
            sxy / sxx
        };
        let (n, s) = (self.n(), self.s());
        let draft = fit(0, &|q| ToolLoad {
            force: Vec2::new(q, 0.0),
            moment: 0.0,
        });
        let moment = fit(1, &|q| ToolLoad {
            force: Vec2::zeros(),
            moment: q,
        });
        let shear = fit(2, &|q| ToolLoad {
            force: q * s,
            moment: 0.0,
        });
        let normal = fit(3, &|q| ToolLoad {
            force: q * n,
            moment: 0.0,
        });
        Ok(Calibration {
            draft,
            moment,
            shear,
            normal,
        })
    }

    /// Loads from readings: M and Fs always from their bridges; Fn from the normal bridge (first
    /// method) or from Fx and Fs (second method, Eq. 3.17); L1 = (M - Fs L2) / Fn (Eq. 3.12),
    /// a = l_o - L1, b = a / H.
    pub fn reconstruct(&self, r: &Readings, cal: &Calibration, method: Method) -> Reconstructed {
        let m = cal.moment * r.moment;
        let fs = cal.shear * r.shear;
        let fnn = match method {
            Method::First => cal.normal * r.normal,
            Method::Second => (cal.draft * r.draft + fs * self.alpha.cos()) / self.alpha.sin(),
        };
        let force = fnn * self.n() + fs * self.s();
        let a = (fnn != 0.0).then(|| self.l_o - (m - fs * self.l2) / fnn);
        Reconstructed {
            normal: fnn,
            shear: fs,
            moment: m,
            force,
            application_distance: a,
            b: a.zip(self.blade_height).map(|(a, h)| a / h),
        }
    }

    /// Standard deviations of the reconstructed (draft, moment, shear, normal) loads caused by a
    /// gauge strain noise of standard deviation `strain_std` (propagated through the bridges:
    /// sqrt(2) sigma for the half bridge, 2 sigma for the full bridges, times Ks / 4, over the
    /// sensitivity).
    pub fn noise_std(&self, strain_std: Real) -> [Real; 4] {
        let s = self.sensitivities();
        let ks = self.gauge_factor;
        let full = 0.25 * ks * 2.0 * strain_std;
        let half = 0.25 * ks * std::f64::consts::SQRT_2 * strain_std;
        // The Poisson bridge's transverse gauges carry the same noise as the axial ones.
        [full / s[0], half / s[1], full / s[2], full / s[3]]
    }
}

/// A standard normal variate (Box-Muller).
fn standard_normal(rng: &mut ChaCha8Rng) -> Real {
    use rand::Rng;
    let u1: Real = rng.gen_range(Real::EPSILON..1.0);
    let u2: Real = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::BladeSpec;
    use granular_core::math::cross;

    fn blade(alpha_deg: Real) -> (crate::geometry::BladeGeometry, Transducer) {
        let g = BladeSpec {
            rake_deg: alpha_deg,
            ..Default::default()
        }
        .geometry(0.5, 0.6);
        let t = Transducer::for_blade(&g);
        (g, t)
    }

    /// A load Fn, Fs acting at distance a up the face, as (F, M about O).
    fn load_at(g: &crate::geometry::BladeGeometry, fnn: Real, fs: Real, a: Real) -> ToolLoad {
        let f = fnn * g.n + fs * g.s;
        ToolLoad {
            force: f,
            moment: cross(g.tip + a * g.s - g.transducer_point, f),
        }
    }

    #[test]
    fn wheatstone_relation() {
        assert_eq!(wheatstone(2.0, [1e-3; 4]), 0.0);
        assert!((wheatstone(2.0, [1e-3, 0.0, 0.0, 0.0]) - 0.5e-3).abs() < 1e-18);
        assert!((wheatstone(2.1, [1.0, -1.0, 1.0, -1.0]) - 2.1).abs() < 1e-15);
    }

    #[test]
    fn bridges_match_their_closed_forms_and_reject_other_loads() {
        let (g, t) = blade(70.0);
        let ks = t.gauge_factor;
        let (e, z, a, nu) = (
            t.tube.young,
            t.tube.section_modulus,
            t.tube.area,
            t.tube.poisson,
        );
        let l = load_at(&g, 150.0, -40.0, 0.06);
        let st = t.strains(&l, 0.0);
        let fnn = l.force.dot(&g.n);
        let fs = l.force.dot(&g.s);
        let rel = |x: Real, y: Real| (x - y).abs() / y.abs();
        // Eq. 3.5, 3.8, 3.10, 3.15.
        assert!(rel(wheatstone(ks, st.moment), ks * l.moment / (2.0 * e * z)) < 1e-12);
        assert!(
            rel(
                wheatstone(ks, st.shear),
                0.5 * ks * (1.0 + nu) * fs / (e * a)
            ) < 1e-12
        );
        assert!(rel(wheatstone(ks, st.normal), ks * fnn * t.l4 / (2.0 * e * z)) < 1e-12);
        let m_arm = 0.5 * l.force.x * t.arm_lever;
        assert!(
            rel(
                wheatstone(ks, st.draft),
                ks * m_arm / (t.arm.young * t.arm.section_modulus)
            ) < 1e-12
        );
        // Pure axial load: the moment and normal bridges read nothing.
        let axial = ToolLoad {
            force: 80.0 * g.s,
            moment: 0.0,
        };
        let st = t.strains(&axial, 0.0);
        assert!(wheatstone(ks, st.moment).abs() < 1e-20);
        assert!(wheatstone(ks, st.normal).abs() < 1e-20);
        // Pure moment: the shear and normal bridges read nothing.
        let pure = ToolLoad {
            force: Vec2::zeros(),
            moment: 12.0,
        };
        let st = t.strains(&pure, 0.0);
        assert!(wheatstone(ks, st.shear).abs() < 1e-20);
        assert!(wheatstone(ks, st.normal).abs() < 1e-20);
        // The normal bridge ignores where Fn acts.
        let r1 = t.readings(&load_at(&g, 100.0, 0.0, 0.02), 0.0);
        let r2 = t.readings(&load_at(&g, 100.0, 0.0, 0.15), 0.0);
        assert!(rel(r1.normal, r2.normal) < 1e-12);
        assert!(rel(r1.moment, r2.moment) > 0.1);
    }

    #[test]
    fn dead_weight_calibration_reproduces_eq_3_30() {
        let (_, t) = blade(90.0);
        let c = t.calibrate([200.0, 20.0, 200.0, 200.0], 10).unwrap();
        let th = Calibration::thesis();
        for (x, y) in [
            (c.draft, th.draft),
            (c.moment, th.moment),
            (c.shear, th.shear),
            (c.normal, th.normal),
        ] {
            assert!((x - y).abs() < 1e-10 * y, "{x} vs {y}");
        }
        // Readings are volts of a plausible size (about 1 V per 100 N).
        let r = t.readings(
            &ToolLoad {
                force: Vec2::new(100.998, 0.0),
                moment: 0.0,
            },
            0.0,
        );
        assert!((r.draft - 1.0).abs() < 1e-12);
    }

    #[test]
    fn synthetic_loads_round_trip_exactly() {
        for alpha in [60.0, 70.0, 80.0, 90.0] {
            let (g, t) = blade(alpha);
            let cal = t.calibrate([200.0, 20.0, 200.0, 200.0], 5).unwrap();
            let cases = [
                (120.0, -30.0, 0.05),
                (40.0, 15.0, 0.11),
                (300.0, -90.0, 0.02),
            ];
            let samples: Vec<_> = cases
                .iter()
                .enumerate()
                .map(|(k, &(n, s, a))| (k as Real * 0.01, load_at(&g, n, s, a), 1.0))
                .collect();
            let rec = t.record(&samples).unwrap();
            for (method, (&(n, s, a), r)) in [Method::First, Method::Second]
                .iter()
                .flat_map(|m| std::iter::repeat(*m).zip(cases.iter().zip(&rec)))
            {
                let out = t.reconstruct(r, &cal, method);
                let tol = 1e-9;
                assert!((out.normal - n).abs() < tol * n.abs(), "{alpha} {method:?}");
                assert!((out.shear - s).abs() < tol * s.abs());
                let l = load_at(&g, n, s, a);
                assert!((out.moment - l.moment).abs() < tol * l.moment.abs());
                assert!((out.force - l.force).norm() < tol * l.force.norm());
                let got = out.application_distance.unwrap();
                assert!((got - a).abs() < 1e-9, "{alpha} {method:?}: {got} vs {a}");
                assert!((out.b.unwrap() - a / g.height).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn bucket_transducer_gives_fx_fy_m() {
        let t = Transducer::for_bucket();
        let cal = t.calibrate([200.0, 20.0, 200.0, 200.0], 4).unwrap();
        let l = ToolLoad {
            force: Vec2::new(85.0, -140.0),
            moment: -9.5,
        };
        let r = t.record(&[(0.0, l, 1.0)]).unwrap();
        for m in [Method::First, Method::Second] {
            let out = t.reconstruct(&r[0], &cal, m);
            assert!((out.force - l.force).norm() < 1e-9 * l.force.norm());
            assert!((out.moment - l.moment).abs() < 1e-9 * 9.5);
            assert!(out.b.is_none());
        }
        // From the readings to the application point on the bucket outline (Eqs. 3.18-3.29): a
        // force at a known point of the floor comes back there.
        let g = crate::geometry::BucketSpec::default().geometry(Vec2::new(0.3, 0.3));
        let p = Vec2::new(0.07, -0.06);
        let f = Vec2::new(40.0, -120.0);
        let l = ToolLoad {
            force: f,
            moment: cross(p - g.spec.transducer_point, f),
        };
        let r = t.record(&[(0.0, l, 1.0)]).unwrap();
        let out = t.reconstruct(&r[0], &cal, Method::Second);
        let pts = g.application_points(out.force, out.moment);
        assert!(
            pts.iter()
                .any(|(face, q)| *face == crate::geometry::BucketFace::Bottom
                    && (q - p).norm() < 1e-9)
        );
    }

    #[test]
    fn zeroing_cancels_bearing_friction() {
        let (g, mut t) = blade(90.0);
        t.bearing_friction = 7.5;
        let l = load_at(&g, 100.0, -20.0, 0.06);
        let r = t.record(&[(0.0, l, 1.0), (0.1, l, -1.0)]).unwrap();
        let cal = Calibration::thesis();
        for x in &r {
            let out = t.reconstruct(x, &cal, Method::Second);
            assert!((out.force.x - l.force.x).abs() < 1e-9 * 100.0);
        }
        // Without zeroing the arm force would be off by the friction.
        let raw = t.readings(&l, 1.0);
        assert!((cal.draft * raw.draft - l.force.x - 7.5).abs() < 1e-9);
    }

    #[test]
    fn gauge_noise_has_the_propagated_spread() {
        let (g, mut t) = blade(80.0);
        let sigma = 2e-6;
        t.noise = Some(GaugeNoise {
            strain_std: sigma,
            seed: 7,
        });
        let l = load_at(&g, 150.0, -40.0, 0.07);
        let n = 4000;
        let samples: Vec<_> = (0..n).map(|k| (k as Real * 1e-3, l, 1.0)).collect();
        let rec = t.record(&samples).unwrap();
        let cal = Calibration::thesis();
        let out: Vec<_> = rec
            .iter()
            .map(|r| t.reconstruct(r, &cal, Method::First))
            .collect();
        let expected = t.noise_std(sigma);
        let fx: Vec<_> = rec.iter().map(|r| cal.draft * r.draft).collect();
        let series: [(Vec<Real>, Real, Real); 4] = [
            (fx, l.force.x, expected[0]),
            (
                out.iter().map(|o| o.moment).collect(),
                l.moment,
                expected[1],
            ),
            (out.iter().map(|o| o.shear).collect(), -40.0, expected[2]),
            (out.iter().map(|o| o.normal).collect(), 150.0, expected[3]),
        ];
        for (k, (v, truth, sd)) in series.iter().enumerate() {
            let mean = v.iter().sum::<Real>() / n as Real;
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (n - 1) as Real;
            // The mean within 4.5 standard errors; the spread within 5 % (the standard error of
            // a sample standard deviation is 1 / sqrt(2 n) = 1.1 %).
            assert!(
                (mean - truth).abs() < 4.5 * sd / (n as Real).sqrt(),
                "{k}: {mean} vs {truth}"
            );
            assert!(
                (var.sqrt() / sd - 1.0).abs() < 0.05,
                "{k}: {} vs {sd}",
                var.sqrt()
            );
        }
        // The noise is seeded: the same seed gives the same record.
        assert_eq!(t.record(&samples[..10]).unwrap(), rec[..10].to_vec());
    }

    #[test]
    fn low_pass_filter_step_and_sine() {
        let (g, mut t) = blade(90.0);
        let tau = 0.05;
        t.filter_time_constant = Some(tau);
        let cal = Calibration::thesis();
        let dt = 1e-3;
        let l1 = load_at(&g, 100.0, 0.0, 0.05);
        // Step from zero at t = 0+: the output is 1 - exp(-t / tau) of the final value.
        let samples: Vec<_> = (0..400)
            .map(|k| {
                let load = if k == 0 { ToolLoad::default() } else { l1 };
                (k as Real * dt, load, 1.0)
            })
            .collect();
        let rec = t.record(&samples).unwrap();
        for (k, r) in rec.iter().enumerate() {
            let time = k as Real * dt;
            let expected = 100.0 * (1.0 - (-time / tau).exp());
            assert!((cal.draft * r.draft - expected).abs() < 1e-9, "{k}");
        }
        // A sine of angular frequency w is attenuated by 1 / sqrt(1 + (w tau)^2).
        let w = 40.0;
        let dt = 1e-4;
        let samples: Vec<_> = (0..20_000)
            .map(|k| {
                let time = k as Real * dt;
                (
                    time,
                    ToolLoad {
                        force: Vec2::new(50.0 * (w * time).sin(), 0.0),
                        moment: 0.0,
                    },
                    1.0,
                )
            })
            .collect();
        let rec = t.record(&samples).unwrap();
        let amp = rec[10_000..]
            .iter()
            .map(|r| (cal.draft * r.draft).abs())
            .fold(0.0, Real::max);
        let expected = 50.0 / (1.0 + (w * tau).powi(2)).sqrt();
        assert!((amp / expected - 1.0).abs() < 0.01, "{amp} vs {expected}");
    }
}
