//! Files that appear whole or not at all.

use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use super::{OutputError, Rewind};

/// A file written to a temporary sibling and renamed into place on [`AtomicFile::commit`].
///
/// Dropping it without committing deletes the temporary, so a failed plan never leaves a
/// partial file, and an existing file at the destination is untouched until the rename.
pub struct AtomicFile {
    dest: PathBuf,
    writer: BufWriter<NamedTempFile>,
}

impl AtomicFile {
    /// Creates the temporary file beside `dest` (same file system, so the rename is atomic).
    pub fn create(dest: &Path) -> Result<AtomicFile, OutputError> {
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let io = |source| OutputError::Io {
            path: dest.to_path_buf(),
            source,
        };
        let name = dest
            .file_name()
            .map(|n| format!(".{}.", n.to_string_lossy()))
            .unwrap_or_else(|| ".pwm-plan.".into());
        let mut builder = tempfile::Builder::new();
        builder.prefix(&name).suffix(".tmp");
        // A temporary file is private (0600); the result is an ordinary file, readable by the
        // executor and by CI artifact collectors.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o644));
        }
        let temp = builder.tempfile_in(dir).map_err(io)?;
        Ok(AtomicFile {
            dest: dest.to_path_buf(),
            writer: BufWriter::with_capacity(1 << 16, temp),
        })
    }

    /// The final path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Flushes, syncs and renames the file into place.
    pub fn commit(self) -> Result<(), OutputError> {
        let io = |source| OutputError::Io {
            path: self.dest.clone(),
            source,
        };
        let temp = self.writer.into_inner().map_err(|e| io(e.into_error()))?;
        temp.as_file().sync_all().map_err(io)?;
        temp.persist(&self.dest).map_err(|e| io(e.error))?;
        Ok(())
    }

    /// Writes a whole small file atomically.
    pub fn write_all(dest: &Path, bytes: &[u8]) -> Result<(), OutputError> {
        let mut f = AtomicFile::create(dest)?;
        f.write_all(bytes).map_err(|source| OutputError::Io {
            path: dest.to_path_buf(),
            source,
        })?;
        f.commit()
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.flush()
    }
}

impl Rewind for AtomicFile {
    /// Empties the temporary file (the destination is untouched until the commit).
    fn rewind(&mut self) -> std::io::Result<()> {
        self.writer.flush()?;
        let file = self.writer.get_mut().as_file_mut();
        file.set_len(0)?;
        file.seek(SeekFrom::Start(0))?;
        Ok(())
    }
}

/// Whether two paths name the same existing file (an output must never overwrite an input).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rewound_file_holds_only_what_was_written_after() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("out.csv");
        let mut f = AtomicFile::create(&dest).unwrap();
        // More than the buffer holds, so part of it reached the file before the rewind.
        f.write_all(&vec![b'x'; 200_000]).unwrap();
        f.rewind().unwrap();
        f.write_all(b"kept\n").unwrap();
        assert!(!dest.exists());
        f.commit().unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"kept\n");
    }
}
