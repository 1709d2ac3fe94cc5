//! Contact laws: each law is one file with two plain functions on [`PairParams`] -
//! the elastic normal response and the shear stiffness - registered on one line in
//! [`contact_laws!`]. The rest of the contact response (incremental shear, Coulomb slip,
//! dashpots, rolling resistance) is shared by all laws in [`super::response`].
//!
//! Adding a law: write `my_law.rs` with `pub fn normal(p: &PairParams, k: &ContactGeometry)
//! -> NormalResponse` and `pub fn shear_stiffness(p: &PairParams, k: &ContactGeometry, fn_elastic:
//! Real) -> Real`, then add `MyLaw => my_law` to the `contact_laws!` line below, and a `case
//! LAW_MY_LAW` to the two `switch`es of the GPU's `common.wgsl` (the test
//! `every_registered_law_has_its_case_in_the_kernels` fails until it has them).

use crate::contact::PairParams;
use crate::math::Real;
use serde::{Deserialize, Serialize};

pub mod hertz_mindlin;
pub mod linear;

/// Geometry of one contact that the laws need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactGeometry {
    /// Overlap U > 0 [m].
    pub overlap: Real,
    /// Effective radius R~ = 2 Ri Rj / (Ri + Rj) for a disk pair (PFC's Hertz definition),
    /// Ri for a disk on a wall [m].
    pub hertz_radius: Real,
}

/// Elastic normal response of a law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalResponse {
    /// Elastic normal force (repulsive positive) [N].
    pub force: Real,
    /// Tangent stiffness dF/dU [N/m] (used by the time-step estimate and the dashpots).
    pub tangent_stiffness: Real,
    /// Elastic energy stored in the normal spring [J].
    pub strain_energy: Real,
}

macro_rules! contact_laws {
    ($($variant:ident => $module:ident),* $(,)?) => {
        /// The registered contact laws.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
        pub enum LawKind {
            #[default]
            $(
                #[doc = concat!("See [`", stringify!($module), "`].")]
                $variant,
            )*
        }

        impl LawKind {
            /// All registered laws.
            pub const ALL: &'static [LawKind] = &[$(LawKind::$variant),*];

            /// The law's name as written in input files (the module name).
            pub fn name(self) -> &'static str {
                match self { $(LawKind::$variant => stringify!($module)),* }
            }

            /// The law's code in the GPU's pair table (its index in [`LawKind::ALL`]).
            pub fn code(self) -> u32 {
                LawKind::ALL.iter().position(|&l| l == self).expect("registered") as u32
            }

            /// The name of the WGSL constant that holds [`LawKind::code`] (`LAW_` and the name
            /// in capitals): the kernels' `switch` on a pair's law has a `case` of it for every
            /// law (a test checks it), and a case of a law no longer registered does not compile.
            pub fn wgsl_constant(self) -> String {
                format!("LAW_{}", self.name().to_uppercase())
            }

            /// Looks a law up by name.
            pub fn from_name(name: &str) -> Option<LawKind> {
                match name { $(stringify!($module) => Some(LawKind::$variant),)* _ => None }
            }

            /// Elastic normal response.
            #[inline(always)]
            pub fn normal(self, p: &PairParams, g: &ContactGeometry) -> NormalResponse {
                match self { $(LawKind::$variant => $module::normal(p, g)),* }
            }

            /// Shear stiffness for the incremental shear update.
            #[inline(always)]
            pub fn shear_stiffness(self, p: &PairParams, g: &ContactGeometry, fn_elastic: Real) -> Real {
                match self { $(LawKind::$variant => $module::shear_stiffness(p, g, fn_elastic)),* }
            }
        }
    };
}

contact_laws!(Linear => linear, HertzMindlin => hertz_mindlin);
