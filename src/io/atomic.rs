//! Files that appear whole or not at all.

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use tempfile::NamedTempFile;

use crate::types::OutputError;

/// The temporary files of every live [`AtomicFile`], for [`remove_temporaries_on_signals`].
///
/// A file is created and registered under the lock, and committed (renamed or unlinked) and
/// unregistered under it, so the handler, which takes the lock and keeps it until the process
/// ends, sees every temporary that exists and no new one appears after it has looked.
static LIVE: Mutex<Live> = Mutex::new(Live {
    next: 0,
    paths: BTreeMap::new(),
});

struct Live {
    next: u64,
    paths: BTreeMap<u64, PathBuf>,
}

fn live() -> MutexGuard<'static, Live> {
    // Nothing panics while holding the lock; a poisoned registry is still whole.
    LIVE.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Unregisters a temporary file when its [`AtomicFile`] is dropped without a commit.
struct Registered(u64);

impl Drop for Registered {
    fn drop(&mut self) {
        live().paths.remove(&self.0);
    }
}

/// Installs handlers for SIGINT (Ctrl-C), SIGTERM and SIGHUP that remove the temporary files
/// of every live [`AtomicFile`] (a long plan's trajectory is hundreds of MB) and end the
/// process with the conventional code 128 + the signal: 130, 143 and 129. The handler runs on
/// a thread of its own (signal-hook's iterator), not in the signal context, so it may take
/// locks and delete files. A file being committed is finished first: the destination is
/// whole or untouched. Call it once, from the binary; a library user keeps its own handling.
pub fn remove_temporaries_on_signals() -> std::io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Held until the process ends: no temporary is made after this.
                let registry = live();
                for path in registry.paths.values() {
                    let _ = std::fs::remove_file(path);
                }
                std::process::exit(128 + signal);
            }
        })?;
    Ok(())
}

/// A writer that can drop everything written to it and start again, for
/// [`SampleSink::restart`](crate::types::SampleSink::restart).
pub trait Rewind: Write {
    /// Empties the output; the next write goes at its start.
    fn rewind(&mut self) -> std::io::Result<()>;

    /// Flushes, and makes what was written durable where that is slow, so that a later
    /// commit has little left to wait for.
    fn settle(&mut self) -> std::io::Result<()> {
        self.flush()
    }
}

/// In memory, as in the benchmark.
impl Rewind for Vec<u8> {
    fn rewind(&mut self) -> std::io::Result<()> {
        self.clear();
        Ok(())
    }
}

/// A file written to a temporary sibling and renamed into place on [`AtomicFile::commit`].
///
/// Dropping it without committing deletes the temporary, so a failed plan never leaves a
/// partial file, and an existing file at the destination is untouched until the rename.
///
/// A destination that is not a file nor a directory (`/dev/null`, a named pipe) is not
/// renamed over, which would put a file in the device's place: the temporary is made in the
/// system's temporary directory and copied into it on the commit, so a reader still gets
/// all or nothing.
pub struct AtomicFile {
    dest: PathBuf,
    writer: BufWriter<NamedTempFile>,
    /// Whether the commit copies into `dest` instead of renaming onto it.
    copy: bool,
    /// Its entry among the live temporaries (dropped after `writer`, which deletes the file).
    entry: Registered,
    /// Bytes written, and how far the file's writeback has been started ([`Writeback`]).
    writeback: Writeback,
    /// Syncs what has been written back, once the file has grown past [`WRITEBACK`].
    syncer: Option<Syncer>,
}

/// Syncs a file's data on a thread of its own while it is being written. A sync waits for
/// the disk to hold everything written since the last one, and on a virtual disk that
/// includes emptying the host's cache: one sync at the end of a 200 MB trajectory waited
/// about a fifth of a second, most of it for data written long before. Synced as it goes,
/// the last sync waits for the last stretch.
struct Syncer {
    /// A request to sync; one waiting is enough, as a sync covers everything before it.
    ask: SyncSender<()>,
    /// The first error of a sync, if any.
    thread: JoinHandle<std::io::Result<()>>,
}

impl Syncer {
    /// A thread calling `sync` (of a handle on the temporary's open file) when asked, until
    /// it fails; `None` if no thread can be had (then the last sync does it all).
    fn spawn(mut sync: impl FnMut() -> std::io::Result<()> + Send + 'static) -> Option<Syncer> {
        let (ask, asked) = sync_channel(1);
        let thread = std::thread::Builder::new()
            .name("file sync".into())
            .spawn(move || {
                for () in asked {
                    sync()?;
                }
                Ok(())
            })
            .ok()?;
        Some(Syncer { ask, thread })
    }

    /// Asks for a sync, unless one is already waiting.
    fn request(&self) {
        // Full: a sync is asked for already. Disconnected: a sync failed, and its error
        // waits for `finish`.
        let _: Result<(), TrySendError<()>> = self.ask.try_send(());
    }

    /// Waits for the sync in progress; the first error of any.
    fn finish(self) -> std::io::Result<()> {
        drop(self.ask);
        self.thread
            .join()
            .unwrap_or_else(|_| Err(std::io::Error::other("the file's sync thread panicked")))
    }
}

/// Bytes written before their writeback to disk is started: a long trajectory may otherwise
/// stay in the page cache (below the kernel's own threshold) and its sync before the commit
/// wait for all of it; started as it is written, the disk writes while the planner plans and
/// the sync waits for the last stretch.
const WRITEBACK: u64 = 8 << 20;

/// The capacity of an [`AtomicFile`]'s buffer: a write at least as large goes past it.
pub const BUFFER: usize = 1 << 16;

/// How far an [`AtomicFile`]'s writeback has come.
#[derive(Clone, Copy, Debug, Default)]
struct Writeback {
    written: u64,
    started: u64,
}

impl AtomicFile {
    /// Creates the temporary file beside `dest` (same file system, so the rename is atomic).
    pub fn create(dest: &Path) -> Result<AtomicFile, OutputError> {
        let copy = std::fs::metadata(dest).is_ok_and(|m| {
            let t = m.file_type();
            !t.is_file() && !t.is_dir()
        });
        let temp_dir = std::env::temp_dir();
        let dir = match dest.parent() {
            _ if copy => temp_dir.as_path(),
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
        let mut registry = live();
        let temp = builder.tempfile_in(dir).map_err(io)?;
        let id = registry.next;
        registry.next += 1;
        registry.paths.insert(id, temp.path().to_path_buf());
        Ok(AtomicFile {
            dest: dest.to_path_buf(),
            writer: BufWriter::with_capacity(BUFFER, temp),
            copy,
            entry: Registered(id),
            writeback: Writeback::default(),
            syncer: None,
        })
    }

    /// The final path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Flushes, syncs and renames the file into place (or copies it into a device or pipe).
    pub fn commit(self) -> Result<(), OutputError> {
        self.not_an_input()?;
        let copy = self.commit_in(&mut live())?;
        copy.map_or(Ok(()), PendingCopy::run)
    }

    /// Commits `first`, then `second`; if `second` fails, `first` is taken back. A signal
    /// that arrives meanwhile waits for both renames, so neither file appears without the
    /// other (a trajectory and its report). A copy into a device or pipe cannot be taken
    /// back, so it goes first: if it fails, neither file is renamed into place.
    pub fn commit_both(first: AtomicFile, second: AtomicFile) -> Result<(), OutputError> {
        first.not_an_input()?;
        second.not_an_input()?;
        let first = first.copied_first()?;
        match (first, second.copied_first()?) {
            (Some(first), Some(second)) => {
                let mut registry = live();
                let dest = first.dest.clone();
                first.commit_in(&mut registry)?;
                second.commit_in(&mut registry).inspect_err(|_| {
                    let _ = std::fs::remove_file(&dest);
                })?;
                Ok(())
            }
            (Some(only), None) | (None, Some(only)) => only.commit(),
            (None, None) => Ok(()),
        }
    }

    /// Commits now a file that is copied into a device or pipe; `Some` of one to rename.
    fn copied_first(self) -> Result<Option<AtomicFile>, OutputError> {
        if self.copy {
            self.commit().map(|()| None)
        } else {
            Ok(Some(self))
        }
    }

    /// Renames the file into place with the registry of live temporaries locked; a copy into
    /// a device or pipe is returned to run after the lock is released (it may block on the
    /// reader, and a signal must still end the process).
    fn commit_in(self, registry: &mut Live) -> Result<Option<PendingCopy>, OutputError> {
        let AtomicFile {
            dest,
            writer,
            copy,
            entry,
            syncer,
            ..
        } = self;
        // Unregistered here, under the lock the caller holds (its own drop would lock again).
        registry.paths.remove(&entry.0);
        std::mem::forget(entry);
        let io = |source| OutputError::Io {
            path: dest.clone(),
            source,
        };
        let temp = writer.into_inner().map_err(|e| io(e.into_error()))?;
        syncer.map_or(Ok(()), Syncer::finish).map_err(io)?;
        if copy {
            // The temporary's name goes now; the open file stays readable.
            return Ok(Some(PendingCopy {
                file: temp.into_file(),
                dest,
            }));
        }
        temp.as_file().sync_all().map_err(io)?;
        temp.persist(&dest).map_err(|e| io(e.error))?;
        Ok(None)
    }

    /// Refuses a destination that the process read as an input ([`crate::input::was_read`]):
    /// the options that name files are many, and no output may replace any of them.
    fn not_an_input(&self) -> Result<(), OutputError> {
        if crate::input::was_read(&self.dest) {
            return Err(OutputError::SameAsInput {
                path: self.dest.clone(),
            });
        }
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

/// A committed file still to be copied into its device or pipe.
struct PendingCopy {
    file: std::fs::File,
    dest: PathBuf,
}

impl PendingCopy {
    fn run(mut self) -> Result<(), OutputError> {
        let io = |source| OutputError::Io {
            path: self.dest.clone(),
            source,
        };
        let mut out = std::fs::OpenOptions::new()
            .write(true)
            .open(&self.dest)
            .map_err(io)?;
        self.file.seek(SeekFrom::Start(0)).map_err(io)?;
        std::io::copy(&mut self.file, &mut out).map_err(io)?;
        out.flush().map_err(io)
    }
}

impl AtomicFile {
    /// Starts the writeback of what reached the file since the last start, without waiting
    /// for it, and asks the [`Syncer`] to sync it; [`Rewind::settle`] and the commit wait for
    /// both and report the first error of either. Never for a copy into a device or pipe,
    /// which is never synced ([`Write::write`] does not call it there).
    fn start_writeback(&mut self) {
        // What the buffer holds has not reached the file yet.
        let end = self.writeback.written - self.writer.buffer().len() as u64;
        let start = self.writeback.started;
        if end <= start {
            return;
        }
        #[cfg(target_os = "linux")]
        {
            use std::os::fd::AsRawFd;
            let fd = self.writer.get_ref().as_file().as_raw_fd();
            let (Ok(offset), Ok(len)) = (i64::try_from(start), i64::try_from(end - start)) else {
                return;
            };
            // SAFETY: a plain system call on a file descriptor this value owns, open for its
            // whole life; it reads no memory of ours. Its result is only a hint: the sync
            // reports any error.
            unsafe {
                libc::sync_file_range(fd, offset, len, libc::SYNC_FILE_RANGE_WRITE);
            }
        }
        self.writeback.started = end;
        if self.syncer.is_none() {
            let file = self.writer.get_ref().as_file().try_clone().ok();
            self.syncer = file.and_then(|f| Syncer::spawn(move || f.sync_data()));
        }
        if let Some(s) = &self.syncer {
            s.request();
        }
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.writer.write(buf)?;
        self.writeback.written += n as u64;
        if !self.copy && self.writeback.written - self.writeback.started >= WRITEBACK {
            self.start_writeback();
        }
        Ok(n)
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
        self.writeback = Writeback::default();
        Ok(())
    }

    /// Flushes and syncs the temporary's data: what is left of the writeback of a long
    /// trajectory (started as it was written, `WRITEBACK`) is waited for on the writer's
    /// thread, not in the commit.
    /// A copy into a device or pipe is not synced (nor is it in the commit).
    fn settle(&mut self) -> std::io::Result<()> {
        self.writer.flush()?;
        if self.copy {
            return Ok(());
        }
        if let Some(s) = self.syncer.take() {
            s.finish()?;
        }
        self.writer.get_ref().as_file().sync_data()
    }
}

/// Whether two paths name the same existing file (an output must never overwrite an input).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Takes back the files a run already put in place when a later output of the run fails:
/// the regular files among `paths` are removed. A device or a pipe the run copied into (`-o
/// /dev/null`, a FIFO) cannot be taken back, and is left as it was.
pub fn take_back(paths: &[&Path]) {
    for p in paths {
        if std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file()) {
            let _ = std::fs::remove_file(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taking_back_removes_regular_files_only() {
        let dir = tempfile::tempdir().unwrap();
        let (file, folder) = (dir.path().join("plan.csv"), dir.path().join("sub"));
        std::fs::write(&file, "t\n").unwrap();
        std::fs::create_dir(&folder).unwrap();
        take_back(&[&file, &folder, &dir.path().join("missing.csv")]);
        assert!(!file.exists());
        assert!(folder.is_dir());
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_named_pipe_gets_the_bytes_and_stays_a_pipe() {
        use std::io::Read;
        use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("out.csv");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            return; // no mkfifo here: nothing to test with
        }
        // The reader opens first, without waiting for a writer (O_NONBLOCK on Linux).
        let mut reader = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(0o4000)
            .open(&fifo)
            .unwrap();
        let mut f = AtomicFile::create(&fifo).unwrap();
        f.write_all(b"t,layer\n0,0\n").unwrap();
        f.commit().unwrap();
        assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
        let mut got = Vec::new();
        reader.read_to_end(&mut got).unwrap();
        assert_eq!(got, b"t,layer\n0,0\n");
        // Nothing was left beside it.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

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

    /// Past several writeback starts, a rewind, and more starts: the file holds exactly what
    /// was written after the rewind, and the writeback's count starts again with it; a
    /// syncer was asked to sync it on the way.
    #[test]
    fn a_file_written_back_as_it_goes_holds_its_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("out.csv");
        let mut f = AtomicFile::create(&dest).unwrap();
        let chunk: Vec<u8> = (0..100_003u32).map(|i| (i % 251) as u8).collect();
        let mut expected = Vec::new();
        for _ in 0..(3 * WRITEBACK as usize / chunk.len()) {
            f.write_all(&chunk).unwrap();
        }
        assert!(f.writeback.started >= 2 * WRITEBACK, "{:?}", f.writeback);
        f.rewind().unwrap();
        assert_eq!(f.writeback.written, 0);
        for _ in 0..(WRITEBACK as usize / chunk.len() + 2) {
            f.write_all(&chunk).unwrap();
            expected.extend_from_slice(&chunk);
        }
        assert!(f.writeback.started > 0 && f.writeback.started <= f.writeback.written);
        assert!(f.syncer.is_some(), "the file is synced as it grows");
        f.settle().unwrap();
        f.commit().unwrap();
        assert!(std::fs::read(&dest).unwrap() == expected);
    }

    /// A sync that fails ends the syncer; its error, not a later success, is what `finish`
    /// returns, and asking again after it neither blocks nor panics.
    #[test]
    fn a_failed_background_sync_is_reported() {
        use std::sync::Arc;
        use std::sync::atomic::{AtomicUsize, Ordering};
        let calls = Arc::new(AtomicUsize::new(0));
        let counted = Arc::clone(&calls);
        let syncer = Syncer::spawn(move || match counted.fetch_add(1, Ordering::SeqCst) {
            0 => Ok(()),
            _ => Err(std::io::Error::other("disk gone")),
        })
        .unwrap();
        while calls.load(Ordering::SeqCst) < 2 {
            syncer.request();
            std::thread::yield_now();
        }
        for _ in 0..3 {
            syncer.request();
        }
        let e = syncer.finish().unwrap_err();
        assert_eq!(e.to_string(), "disk gone");
        assert_eq!(calls.load(Ordering::SeqCst), 2, "no sync after the failure");
    }
}
