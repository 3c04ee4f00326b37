//! Reading input files within bounds, before any parser sees them: a size cap on every file
//! (a device such as `/dev/zero`, or a runaway file, must not fill memory) and a depth check
//! on XML ([`xml`]), whose parsers recurse. Used by the specimen readers and the robot loader.
//!
//! Every file read as an input is noted ([`note_read`]), so that no output of the process
//! replaces one ([`crate::io::AtomicFile`] refuses to), whichever option named it: a floor,
//! a URDF or a mesh's pieces beside the robot file, a marker layout.

pub mod xml;

use std::collections::BTreeSet;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The files read as inputs, by their canonical paths.
static READ: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

/// Notes that the file at `path` was read as an input.
pub fn note_read(path: &Path) {
    if let Ok(p) = path.canonicalize() {
        READ.lock().unwrap_or_else(|e| e.into_inner()).insert(p);
    }
}

/// Whether the file at `path`, if there is one, was read as an input.
pub fn was_read(path: &Path) -> bool {
    path.canonicalize()
        .is_ok_and(|p| READ.lock().unwrap_or_else(|e| e.into_inner()).contains(&p))
}

/// Why a file could not be read within its cap.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The operating system refused.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The file holds more than the cap.
    #[error("the file is larger than {} (the limit for this kind of file)", size(*.limit))]
    TooLarge {
        /// The cap, bytes.
        limit: u64,
    },
}

/// Reads at most `limit` bytes of the file at `path`; a larger file (or an endless device) is
/// [`ReadError::TooLarge`] after reading `limit + 1` bytes, never more.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let file = std::fs::File::open(path)?;
    note_read(path);
    let hint = file.metadata().map_or(0, |m| m.len()).min(limit);
    let mut data = Vec::with_capacity(hint as usize);
    file.take(limit + 1).read_to_end(&mut data)?;
    if data.len() as u64 > limit {
        return Err(ReadError::TooLarge { limit });
    }
    Ok(data)
}

/// A byte count for messages: `64 MiB`, `16 KiB`, `100 bytes`.
pub fn size(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 20 && b % (1 << 20) == 0 => format!("{} MiB", b >> 20),
        b if b >= 1 << 10 && b % (1 << 10) == 0 => format!("{} KiB", b >> 10),
        b => format!("{b} bytes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_endless_device_stops_at_the_cap() {
        let dev = Path::new("/dev/zero");
        if !dev.exists() {
            return;
        }
        match read_limited(dev, 1 << 16) {
            Err(ReadError::TooLarge { limit }) => assert_eq!(limit, 1 << 16),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_file_at_the_cap_reads() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f");
        std::fs::write(&p, [7u8; 100]).unwrap();
        assert_eq!(read_limited(&p, 100).unwrap().len(), 100);
        assert!(matches!(
            read_limited(&p, 99),
            Err(ReadError::TooLarge { limit: 99 })
        ));
        assert_eq!(size(64 << 20), "64 MiB");
        assert_eq!(size(100), "100 bytes");
    }
}
