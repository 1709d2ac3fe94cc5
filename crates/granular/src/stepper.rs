//! The backend a run steps on, behind the state access the runner needs. The CPU backend is
//! stepped in place; the GPU backend keeps a host copy of the state that is downloaded after
//! every call to `step` (the runner steps in record-sized chunks) and uploaded again before the
//! next one when the runner changed it (stage motions, side-panel friction loads). The upload
//! carries the contact history, so a re-upload changes no result.

use crate::Error as CliError;
use granular_core::backend::{Backend, CpuBackend, GpuBackend, GpuOptions, GpuPrecision};
use granular_core::error::GranularError;
use granular_core::pipeline::StepReport;
use granular_core::state::State;

/// A CPU or GPU backend with the state access of the runner.
pub enum Stepper {
    /// The CPU backend (stepped in place).
    Cpu(CpuBackend),
    /// The GPU backend with its host copy and whether that copy changed since the upload.
    Gpu {
        /// The device backend.
        backend: Box<GpuBackend>,
        /// The state as of the last download (or as changed by the runner since).
        host: Option<State>,
        /// The host copy changed: upload before stepping.
        dirty: bool,
    },
}

/// The backend names a scenario or flag may give.
pub const BACKENDS: &str = "cpu or gpu";

impl Stepper {
    /// A backend by name: "cpu" with `threads` threads, or "gpu" (f32 unless `precision` is
    /// "f64").
    pub fn new(name: &str, threads: usize, precision: &str) -> Result<Stepper, CliError> {
        match name {
            "cpu" => Ok(Stepper::Cpu(CpuBackend::new(threads)?)),
            "gpu" => {
                let precision = match precision {
                    "f32" => GpuPrecision::F32,
                    "f64" => GpuPrecision::F64,
                    other => {
                        return Err(CliError::Input(format!(
                            "precision = {other} is invalid: expected f32 or f64"
                        )))
                    }
                };
                let backend = GpuBackend::new(GpuOptions {
                    precision,
                    ..GpuOptions::default()
                })?;
                Ok(Stepper::Gpu {
                    backend: Box::new(backend),
                    host: None,
                    dirty: false,
                })
            }
            other => Err(CliError::Input(format!(
                "backend = {other} is invalid: expected {BACKENDS}"
            ))),
        }
    }

    /// "cpu" or "gpu".
    pub fn name(&self) -> &'static str {
        match self {
            Stepper::Cpu(_) => "cpu",
            Stepper::Gpu { .. } => "gpu",
        }
    }

    /// Worker threads (0 for the GPU).
    pub fn threads(&self) -> usize {
        match self {
            Stepper::Cpu(c) => c.threads(),
            Stepper::Gpu { .. } => 0,
        }
    }

    /// Precision and adapter, in words.
    pub fn device(&self) -> String {
        match self {
            Stepper::Cpu(c) => format!("cpu, f64, {} threads", c.threads()),
            Stepper::Gpu { backend, .. } => format!(
                "gpu, {:?}, {}",
                backend.capabilities().precision,
                backend.adapter()
            ),
        }
    }

    /// Takes the state to step.
    pub fn upload(&mut self, state: &State) -> granular_core::error::Result<()> {
        match self {
            Stepper::Cpu(c) => c.upload(state)?,
            Stepper::Gpu {
                backend,
                host,
                dirty,
            } => {
                backend.upload(state)?;
                // The host copy is the prepared state as the device holds it.
                let mut copy = state.clone();
                backend.download(&mut copy)?;
                *host = Some(copy);
                *dirty = false;
            }
        }
        Ok(())
    }

    /// Advances by `n` steps.
    pub fn step(&mut self, n: u64) -> granular_core::error::Result<StepReport> {
        match self {
            Stepper::Cpu(c) => c.step(n),
            Stepper::Gpu {
                backend,
                host,
                dirty,
            } => {
                let state = host.as_mut().ok_or_else(|| {
                    GranularError::invalid("backend", "empty", "a state uploaded before stepping")
                })?;
                if *dirty {
                    backend.upload(state)?;
                    *dirty = false;
                }
                let report = backend.step(n)?;
                backend.download(state)?;
                Ok(report)
            }
        }
    }

    /// The state being stepped.
    pub fn state(&self) -> Option<&State> {
        match self {
            Stepper::Cpu(c) => c.state(),
            Stepper::Gpu { host, .. } => host.as_ref(),
        }
    }

    /// Mutable access to the state (the GPU copy is uploaded again before the next step).
    pub fn state_mut(&mut self) -> Option<&mut State> {
        match self {
            Stepper::Cpu(c) => c.state_mut(),
            Stepper::Gpu { host, dirty, .. } => {
                *dirty = true;
                host.as_mut()
            }
        }
    }
}
