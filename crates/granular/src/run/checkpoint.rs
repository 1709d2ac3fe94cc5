//! The run checkpoint, `DIR/checkpoint.bin`: the format tag, the progress (bincode, with its
//! length), the engine's checkpoint of the state, and a CRC-32 of everything after the tag (the
//! framing stored beds share: [`framed`], [`unframed`]). A
//! damaged file is refused; one whose progress does not fit its scenario too
//! ([`Progress::check_against`]).

use super::Progress;
use crate::Error;
use granular_core::checkpoint;
use granular_core::state::State;
use std::path::Path;

/// The checkpoint's name in a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

const RUN_MAGIC: &[u8; 8] = b"GRNRUN06";

/// A tagged file of a run's: `magic`, the header's length and bytes, the engine's checkpoint of
/// the state, and a CRC-32 of everything after the tag (the header is covered too, the state
/// has its own): a damaged file is refused, not read.
pub(super) fn framed(magic: &[u8; 8], header: &[u8], state: &State) -> Result<Vec<u8>, Error> {
    let st = checkpoint::to_bytes(state)?;
    let mut bytes = magic.to_vec();
    bytes.extend((header.len() as u64).to_le_bytes());
    bytes.extend(header);
    bytes.extend(st);
    let sum = checkpoint::checksum(&bytes[magic.len()..]);
    bytes.extend(sum);
    Ok(bytes)
}

/// The header's bytes and the state of a [`framed`] file's bytes after its tag; `None` when
/// the checksum or the layout does not match.
pub(super) fn unframed(after_tag: &[u8]) -> Option<(&[u8], State)> {
    let body = checkpoint::verified(after_tag)?;
    let n = u64::from_le_bytes(body.get(..8)?.try_into().ok()?);
    let n = usize::try_from(n).ok().filter(|&n| n <= body.len() - 8)?;
    let state = checkpoint::from_bytes(&body[8 + n..]).ok()?;
    Some((&body[8..8 + n], state))
}

/// Writes DIR/checkpoint.bin atomically: the progress and the state, with a CRC-32 of both.
pub fn write_checkpoint(dir: &Path, state: &State, p: &Progress) -> Result<(), Error> {
    let prog = bincode::serialize(p).map_err(|e| Error::Run(e.to_string()))?;
    let bytes = framed(RUN_MAGIC, &prog, state)?;
    checkpoint::write_atomic(&dir.join(CHECKPOINT_FILE), &bytes)?;
    Ok(())
}

/// Reads DIR/checkpoint.bin.
pub fn read_checkpoint(dir: &Path) -> Result<(Progress, State), Error> {
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = std::fs::read(&path).map_err(|e| {
        Error::Input(format!(
            "{}: no checkpoint to resume from: {e}",
            path.display()
        ))
    })?;
    let bad = || Error::Input(format!("{}: not a granular run checkpoint", path.display()));
    if bytes.starts_with(b"GRNRUN01") || bytes.starts_with(b"GRNRUN02") {
        return Err(Error::Input(format!(
            "{}: a checkpoint of an older granular (without a checksum): rerun the scenario with --force",
            path.display()
        )));
    }
    if bytes.starts_with(b"GRNRUN03") {
        return Err(Error::Input(format!(
            "{}: a checkpoint of an older granular (format GRNRUN03, before blades could be placed into a settled bed): rerun the scenario with --force",
            path.display()
        )));
    }
    if bytes.starts_with(b"GRNRUN04") {
        return Err(Error::Input(format!(
            "{}: a checkpoint of an older granular (format GRNRUN04, before stored beds): rerun the scenario with --force",
            path.display()
        )));
    }
    if bytes.starts_with(b"GRNRUN05") {
        return Err(Error::Input(format!(
            "{}: a checkpoint of an older granular (format GRNRUN05, before bonds): rerun the scenario with --force",
            path.display()
        )));
    }
    if bytes.len() < 8 || &bytes[..8] != RUN_MAGIC {
        return Err(bad());
    }
    let damaged = || {
        Error::Input(format!(
            "{}: the checkpoint is damaged (its checksum does not match): it cannot be resumed; \
             rerun the scenario with --force",
            path.display()
        ))
    };
    let (prog, st) = unframed(&bytes[8..]).ok_or_else(damaged)?;
    let p: Progress = bincode::deserialize(prog).map_err(|_| damaged())?;
    Ok((p, st))
}
