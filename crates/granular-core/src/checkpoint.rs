//! Checkpoints: the complete state (contact histories included), serialized with bincode and
//! written atomically (temporary file, then rename), so a run continues bitwise as if it had
//! never stopped.

use crate::error::{GranularError, Result};
use crate::state::State;
use std::io::Write;
use std::path::Path;

/// Format tag written before the state (2: the energy ledger's `removed` term and the bodies'
/// `next_id`; 3: each pair and wall slot's owner pebble; 4: a CRC-32 of the state after it).
const MAGIC: &[u8; 8] = b"GRNCKPT5";

/// Bytes of the checksum that ends a checkpoint.
const CHECKSUM_LEN: usize = 4;

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |e: std::io::Error| GranularError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let tmp = path.with_extension(format!(
        "{}.tmp{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or(""),
        std::process::id()
    ));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = written {
        // A failed write (a full disk) leaves no temporary file behind.
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    std::fs::rename(&tmp, path).map_err(io)
}

/// The CRC-32 (IEEE) of `bytes`, little-endian: what ends a checkpoint, so that a damaged
/// file (one flipped bit) is an error, not a different run or a panic.
pub fn checksum(bytes: &[u8]) -> [u8; CHECKSUM_LEN] {
    crc32fast::hash(bytes).to_le_bytes()
}

/// `bytes` without its checksum, or `None` when it does not match (or is missing).
pub fn verified(bytes: &[u8]) -> Option<&[u8]> {
    let n = bytes.len().checked_sub(CHECKSUM_LEN)?;
    let (payload, sum) = bytes.split_at(n);
    (checksum(payload) == sum).then_some(payload)
}

/// Serializes a state: the format tag, the state (bincode), its checksum.
pub fn to_bytes(state: &State) -> Result<Vec<u8>> {
    let mut out = MAGIC.to_vec();
    bincode::serialize_into(&mut out, state).map_err(|e| GranularError::Io {
        path: "<checkpoint>".into(),
        message: e.to_string(),
    })?;
    let sum = checksum(&out[MAGIC.len()..]);
    out.extend(sum);
    Ok(out)
}

/// Deserializes a state.
pub fn from_bytes(bytes: &[u8]) -> Result<State> {
    for old in [b"GRNCKPT1", b"GRNCKPT2", b"GRNCKPT3", b"GRNCKPT4"] {
        if bytes.starts_with(old) {
            return Err(GranularError::Io {
                path: "<checkpoint>".into(),
                message: format!(
                    "a checkpoint of format {} (an older granular); this version reads format 5: rerun the scenario",
                    old[7] as char
                ),
            });
        }
    }
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(GranularError::Io {
            path: "<checkpoint>".into(),
            message: "not a granular checkpoint".into(),
        });
    }
    let payload = verified(&bytes[MAGIC.len()..]).ok_or_else(|| GranularError::Io {
        path: "<checkpoint>".into(),
        message:
            "corrupt checkpoint: its checksum does not match (the file was damaged or cut short)"
                .into(),
    })?;
    let mut state: State = bincode::deserialize(payload).map_err(|e| GranularError::Io {
        path: "<checkpoint>".into(),
        message: format!("corrupt checkpoint: {e}"),
    })?;
    // A file damaged past its checksum, or crafted, must not reach the kernels' unchecked
    // indexing.
    state
        .check_consistency()
        .map_err(|violation| GranularError::Io {
            path: "<checkpoint>".into(),
            message: format!("corrupt checkpoint: {violation}"),
        })?;
    // Derived, not saved.
    state.contacts.pairs.build_reach();
    Ok(state)
}

/// Saves a checkpoint atomically.
pub fn save(state: &State, path: &Path) -> Result<()> {
    write_atomic(path, &to_bytes(state)?)
}

/// Loads a checkpoint.
pub fn load(path: &Path) -> Result<State> {
    let bytes = std::fs::read(path).map_err(|e| GranularError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    from_bytes(&bytes).map_err(|e| match e {
        GranularError::Io { message, .. } => GranularError::Io {
            path: path.display().to_string(),
            message,
        },
        other => other,
    })
}
