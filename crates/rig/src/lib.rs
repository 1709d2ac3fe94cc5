//! # rig
//!
//! The 2D test rig of the reference thesis (Ch. 3) built on `granular-core`:
//!
//! * [`geometry`]: the glass box (2200 x 820 mm, 200 mm between the panels), the rig tilt, the
//!   flat blade and the bucket of Table G.1 / Fig. 3.10 as closed, one-sided wall bodies with
//!   named parts;
//! * [`transducer`]: virtual strain-gauge force transducers (Sec. 3.4, Eqs. 3.1-3.29): Wheatstone
//!   bridges, dead-weight calibration, reconstruction of Fn, Fs, M, the application height on the
//!   blade and the application point on the bucket, gauge noise and the amplifier's low-pass;
//! * [`constant_depth`]: the constant-depth mode (the material rising above the immersed depth
//!   is removed, as in the thesis's special experiments);
//! * [`side_friction`]: the glass-panel friction model (Janssen-type lateral pressure), as forces
//!   to apply as external loads;
//! * [`analysis`]: the analyses of Ch. 5 and 6 (draft energy, energy shares, application point,
//!   compressibility factor, particle displacement ratios, rupture lines, bucket velocity ratio,
//!   fill percentages) on states and series;
//! * [`fields`]: the particle-scale analyses on plain arrays as a run's frames hold them
//!   (displacement-ratio maps, the 2 % rupture line, velocity fields from tracers, force chains,
//!   the Shear Zone Theory regimes).
//!
//! Units are SI, angles in radians unless a name ends in `_deg`. Rig axes: origin at the lower
//! left corner of the box, x along the trolley motion, y up; the frame tilts with the rig. Tool
//! forces are forces of the tool on the material; moments are counter-clockwise positive.
//!
//! ```
//! use granular_core::math::{cross, Vec2};
//! use granular_core::wall::{VelocityProfile, WallSet};
//! use rig::geometry::{add_blade, BladeSpec};
//! use rig::transducer::{Method, ToolLoad, Transducer};
//!
//! // A 70 deg blade 200 mm deep under a surface at y = 0.5 m, on a locked arm at 10 mm/s.
//! let spec = BladeSpec { rake_deg: 70.0, depth: 0.2, ..Default::default() };
//! let profile = VelocityProfile::Constant { vx: 0.01, vy: 0.0, omega: 0.0 };
//! let mut walls = WallSet::default();
//! let (tool, g) = add_blade(&mut walls, "blade", 0, &spec, 0.3, 0.5, profile).unwrap();
//! assert_eq!(tool.parts.len(), 4);
//! // A load of 100 N normal, -25 N along the face, acting 60 mm up the face.
//! let f = 100.0 * g.n - 25.0 * g.s;
//! let load = ToolLoad { force: f, moment: cross(g.tip + 0.06 * g.s - g.transducer_point, f) };
//! // Through the strain-gauge bridges and back.
//! let t = Transducer::for_blade(&g);
//! let cal = t.calibrate([200.0, 20.0, 200.0, 200.0], 5).unwrap();
//! let readings = t.record(&[(0.0, load, 1.0)]).unwrap();
//! let out = t.reconstruct(&readings[0], &cal, Method::Second);
//! assert!((out.normal - 100.0).abs() < 1e-9 && (out.shear + 25.0).abs() < 1e-9);
//! assert!((out.application_distance.unwrap() - 0.06).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

pub mod analysis;
pub mod constant_depth;
pub mod error;
pub mod fields;
pub mod geometry;
pub mod side_friction;
pub mod transducer;

pub use error::{Result, RigError};
pub use granular_core::math::{Real, Vec2};
