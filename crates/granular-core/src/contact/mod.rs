//! Contacts: laws as plain functions on plain parameter structs, the material pair table, the
//! shared contact response (shear, slip, dashpots, rolling) and the contact store with history.

pub mod law;
pub mod material;
pub mod response;
pub mod store;

pub use law::{ContactGeometry, LawKind, NormalResponse};
pub use material::{Material, MaterialTable, PairOverride, PairParams};
pub use response::{
    contact_response, ContactHistory, ContactKinematics, ContactResponse, DeferredWork,
};
pub use store::{ContactStore, PairList, WallContactList};
