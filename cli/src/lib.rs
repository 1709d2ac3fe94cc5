//! The library side of the `granular` tool: the scenario-file schema, its validation and the
//! located error messages (shared by the binary, the tests and the fuzz target).

pub mod scenario;
