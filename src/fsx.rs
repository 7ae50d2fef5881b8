//! Crash-safe writes into an output directory: every file appears whole or not at all, a
//! directory is replaced in one step, one rlbook writer at a time works in a directory, and what
//! a killed writer left behind is cleaned up by the next one.
//!
//! Everything goes through a [`DirLock`] on the directory being written into. While it holds
//! the lock, a writer creates its temporary files and staging directories under names that
//! start with `.rlbook-`; since no other writer can be half-way through a write at that moment,
//! any such name found when the lock is taken is a leftover of an interrupted run, and
//! [`DirLock::acquire`] removes it (or, for an old copy moved aside, puts it back). Nothing
//! without that prefix is ever removed.
//!
//! A directory is replaced by building the new copy in a sibling staging directory, syncing it,
//! and exchanging the two names in one `renameat2(RENAME_EXCHANGE)` (Linux); the old copy, now
//! under the staging name, is deleted afterwards. Where the exchange is not available the old
//! copy is moved aside first and, if the writer dies between the two renames, moved back by
//! the next writer.
//!
//! The lock is an advisory `flock` held on the directory itself (a lock file on platforms
//! without one), released by the kernel when the process dies however it dies.

pub mod manifest;

use crate::{Error, Result};
use manifest::{Found, Manifest};
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The prefix of every temporary name rlbook creates in an output directory.
pub const TEMP_PREFIX: &str = ".rlbook-";
/// A temporary file: `.rlbook-tmp-<name>-<suffix>`, renamed onto `<name>` when complete.
const TMP: &str = ".rlbook-tmp-";
/// A staging directory: `.rlbook-new-<name>-<suffix>`, exchanged with `<name>` when complete
/// (and so holding the old copy until it is deleted).
const NEW: &str = ".rlbook-new-";
/// The old copy of `<name>` moved aside where directories cannot be exchanged:
/// `.rlbook-old-<name>-<suffix>`.
const OLD: &str = ".rlbook-old-";

/// An exclusive lock on an output directory, held until dropped.
#[derive(Debug)]
pub struct DirLock {
    dir: PathBuf,
    _handle: File,
}

impl DirLock {
    /// Creates `dir` if needed, waits until no other rlbook process writes into it, and cleans
    /// up what an interrupted writer left there.
    pub fn acquire(dir: &Path) -> Result<DirLock> {
        fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let handle = lock_handle(dir)?;
        handle.lock().map_err(|e| Error::io(dir, e))?;
        let lock = DirLock {
            dir: dir.to_path_buf(),
            _handle: handle,
        };
        lock.recover()?;
        Ok(lock)
    }

    /// The locked directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes `bytes` to `<dir>/<name>` whole or not at all: a temporary file beside it is
    /// written, synced and renamed onto it.
    pub fn write_file(&self, name: &str, bytes: &[u8]) -> Result<PathBuf> {
        check_name(name)?;
        self.write_named(name, bytes)
    }

    /// Rewrites the locked directory's list of what rlbook wrote in it
    /// ([`manifest::MANIFEST`]), whole or not at all.
    pub fn write_manifest(&self, list: &Manifest) -> Result<PathBuf> {
        self.write_named(manifest::MANIFEST, list.to_text().as_bytes())
    }

    fn write_named(&self, name: &str, bytes: &[u8]) -> Result<PathBuf> {
        let target = self.dir.join(name);
        let tmp = self.dir.join(format!("{TMP}{name}-{}", suffix()));
        let result = (|| {
            write_synced(&tmp, bytes)?;
            fs::rename(&tmp, &target).map_err(|e| Error::io(&target, e))?;
            sync_dir(&self.dir)
        })();
        if result.is_err() {
            let _ = fs::remove_file(&tmp);
        }
        result.map(|()| target)
    }

    /// A new, empty staging directory for the next copy of `<dir>/<name>`; fill it, then hand
    /// it to [`DirLock::replace_dir`]. Dropped unused, it is removed.
    pub fn stage_dir(&self, name: &str) -> Result<Staged> {
        check_name(name)?;
        let path = self.dir.join(format!("{NEW}{name}-{}", suffix()));
        fs::create_dir(&path).map_err(|e| Error::io(&path, e))?;
        Ok(Staged {
            path,
            name: name.to_string(),
            done: false,
        })
    }

    /// Puts the staged copy in place of `<dir>/<name>` in one step and deletes the old copy.
    /// Every file in the staging directory is synced first.
    pub fn replace_dir(&self, mut staged: Staged) -> Result<PathBuf> {
        let target = self.dir.join(&staged.name);
        sync_tree(&staged.path)?;
        if fs::symlink_metadata(&target).is_err() {
            fs::rename(&staged.path, &target).map_err(|e| Error::io(&target, e))?;
            staged.done = true;
            sync_dir(&self.dir)?;
            return Ok(target);
        }
        match exchange(&staged.path, &target) {
            Ok(()) => {
                // The staging name now holds the old copy; Staged's drop would also remove it,
                // but an error deleting it should be reported.
                sync_dir(&self.dir)?;
                staged.done = true;
                remove_any(&staged.path)?;
            }
            Err(_) => {
                let aside = self.dir.join(format!("{OLD}{}-{}", staged.name, suffix()));
                fs::rename(&target, &aside).map_err(|e| Error::io(&target, e))?;
                if let Err(e) = fs::rename(&staged.path, &target) {
                    let _ = fs::rename(&aside, &target);
                    return Err(Error::io(&target, e));
                }
                staged.done = true;
                sync_dir(&self.dir)?;
                remove_any(&aside)?;
            }
        }
        Ok(target)
    }

    /// Removes every temporary file and staging directory of an interrupted writer, and puts
    /// back an old copy that was moved aside when its replacement never arrived.
    fn recover(&self) -> Result<()> {
        let entries = fs::read_dir(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        let mut names: Vec<String> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| n.starts_with(TEMP_PREFIX))
            .collect();
        names.sort();
        for n in names {
            let path = self.dir.join(&n);
            // A staging directory holds an incomplete new copy or, after the exchange, the old
            // one: either way the name it stands for is complete.
            if n.starts_with(TMP) || n.starts_with(NEW) {
                remove_any(&path)?;
            } else if let Some(rest) = n.strip_prefix(OLD) {
                let original = rest.rsplit_once('-').map(|(name, _)| name).unwrap_or(rest);
                let target = self.dir.join(original);
                if !original.is_empty() && fs::symlink_metadata(&target).is_err() {
                    fs::rename(&path, &target).map_err(|e| Error::io(&target, e))?;
                } else {
                    remove_any(&path)?;
                }
            }
        }
        sync_dir(&self.dir)
    }
}

/// A shared lock on a directory that rlbook writes under a [`DirLock`], held until dropped:
/// while it is held no writer can replace anything in the directory, so everything read from
/// it in that time belongs to one generation. Readers do not wait for each other.
#[derive(Debug)]
pub struct ReadLock {
    _handle: Option<File>,
}

impl ReadLock {
    /// Waits until no rlbook process writes into `dir`, then holds writers off. A directory
    /// that does not exist has nothing to read, and is not created: the lock is then empty.
    ///
    /// Not to be taken by a process that holds the [`DirLock`] of the same directory (the
    /// two locks are separate and the second would wait for the first forever).
    pub fn acquire(dir: &Path) -> Result<ReadLock> {
        #[cfg(unix)]
        {
            let handle = match File::open(dir) {
                Ok(h) => h,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    return Ok(ReadLock { _handle: None });
                }
                Err(e) => return Err(Error::io(dir, e)),
            };
            handle.lock_shared().map_err(|e| Error::io(dir, e))?;
            Ok(ReadLock {
                _handle: Some(handle),
            })
        }
        #[cfg(not(unix))]
        {
            // Without a lock on the directory itself, readers are not held against writers.
            let _ = dir;
            Ok(ReadLock { _handle: None })
        }
    }
}

/// A scratch directory of rlbook's own (`rlbook check` runs everything into one), removed on
/// drop; one whose process died without dropping it (an interrupt, a kill) is removed by the
/// next [`Scratch::create`] in the same parent.
///
/// Each is `.rlbook-scratch-<suffix>` and locked by its process while it lives, so a later one
/// can tell a live scratch directory from a dead one: it removes only those whose lock it can
/// take. It is made under a name the sweep ignores, locked, and only then renamed into view.
#[derive(Debug)]
pub struct Scratch {
    root: PathBuf,
    work: PathBuf,
    _alive: File,
}

/// The prefix of [`Scratch`] directories.
const SCRATCH: &str = ".rlbook-scratch-";
/// The name a [`Scratch`] directory has before its lock is held.
const SCRATCH_PENDING: &str = ".rlbook-pending-scratch-";

impl Scratch {
    /// Removes the scratch directories of dead processes under `parent`, then makes a new one.
    pub fn create(parent: &Path) -> Result<Scratch> {
        Scratch::sweep(parent)?;
        let name = format!("{}-{:x}", suffix(), rand_tag());
        let pending = parent.join(format!("{SCRATCH_PENDING}{name}"));
        let root = parent.join(format!("{SCRATCH}{name}"));
        fs::create_dir(&pending).map_err(|e| Error::io(&pending, e))?;
        let alive = File::open(&pending).map_err(|e| Error::io(&pending, e))?;
        alive.lock().map_err(|e| Error::io(&pending, e))?;
        if let Err(e) = fs::rename(&pending, &root) {
            let _ = fs::remove_dir_all(&pending);
            return Err(Error::io(&root, e));
        }
        // Work happens one level down: a DirLock on the work directory must not meet this one.
        let work = root.join("work");
        fs::create_dir(&work).map_err(|e| Error::io(&work, e))?;
        Ok(Scratch {
            root,
            work,
            _alive: alive,
        })
    }

    /// The directory to work in.
    pub fn path(&self) -> &Path {
        &self.work
    }

    fn sweep(parent: &Path) -> Result<()> {
        let Ok(entries) = fs::read_dir(parent) else {
            return Ok(());
        };
        for e in entries.filter_map(|e| e.ok()) {
            let Ok(name) = e.file_name().into_string() else {
                continue;
            };
            if !name.starts_with(SCRATCH) || !e.file_type().is_ok_and(|t| t.is_dir()) {
                continue;
            }
            let path = e.path();
            let Ok(handle) = File::open(&path) else {
                continue;
            };
            // Taken: its process is gone (the kernel dropped its lock), so it is debris.
            if handle.try_lock().is_ok() {
                let _ = fs::remove_dir_all(&path);
            }
        }
        Ok(())
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.root);
    }
}

/// A few random bits, so that scratch names of processes with the same id do not meet.
fn rand_tag() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(now_nanos());
    h.finish() & 0xffff_ffff
}

fn now_nanos() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// A staging directory from [`DirLock::stage_dir`], removed on drop unless it was put in
/// place.
#[derive(Debug)]
pub struct Staged {
    path: PathBuf,
    name: String,
    done: bool,
}

impl Staged {
    /// The staging directory to fill.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done {
            let _ = fs::remove_dir_all(&self.path);
        }
    }
}

/// The list rlbook writes at the top of a directory it builds as a whole (the HTML book): every
/// file of the build ([`manifest`]), so that a later build knows what is its own to replace.
pub const BUILD_MARKER: &str = ".rlbook-build";

/// Builds a directory that rlbook owns as a whole at `dest`: `build` fills a staging directory
/// beside `dest` (under the lock of `dest`'s parent), which then replaces `dest` in one step.
///
/// Nothing of the user's is replaced: `dest` must be absent, an empty directory, or an earlier
/// build holding nothing but what its list ([`BUILD_MARKER`]) names; with `legacy_ok` set (a
/// default location rlbook built into before it listed its files) an earlier build without a
/// list is replaced too. Anything else in `dest` is named in the error and nothing is written,
/// and this is checked again just before the replacement. `dest` must not be, or contain, any
/// of `protected` (such as the book, the repository or the working directory), nor lie inside
/// any of `sources` (a build inside the directory it copies would copy itself).
pub fn build_owned_dir<T, E: From<Error>>(
    dest: &Path,
    protected: &[&Path],
    sources: &[&Path],
    legacy_ok: bool,
    build: impl FnOnce(&Path) -> std::result::Result<T, E>,
) -> std::result::Result<T, E> {
    // Resolved first, so that `..`, `.` and symbolic links name the directory they stand for.
    // Nothing is created before every check has passed: a refused build writes nothing.
    let dest = &resolve_without_creating(dest)?;
    let (parent, name) = split(dest)?;
    let full = dest;
    for p in protected {
        if let Ok(p) = p.canonicalize()
            && p.starts_with(full)
        {
            return Err(refuse_build(
                dest,
                format!("it is or contains {}, which the build needs", p.display()),
            )
            .into());
        }
    }
    for p in sources {
        if let Ok(p) = p.canonicalize()
            && full.starts_with(&p)
        {
            return Err(refuse_build(
                dest,
                format!("it is inside {}, which the build copies", p.display()),
            )
            .into());
        }
    }
    ensure_own_build(dest, legacy_ok)?;
    fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
    let lock = DirLock::acquire(&parent)?;
    let staged = lock.stage_dir(&name)?;
    let value = build(staged.path())?;
    let list = Manifest::of(staged.path(), BUILD_MARKER)?;
    write_synced(&staged.path().join(BUILD_MARKER), list.to_text().as_bytes())?;
    // Someone may have put a file into the old build while this one was made.
    ensure_own_build(dest, legacy_ok)?;
    lock.replace_dir(staged)?;
    Ok(value)
}

fn refuse_build(dest: &Path, why: String) -> Error {
    Error::io(
        dest,
        std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            format!("refusing to build here: {why}"),
        ),
    )
}

/// Fails unless `dest` is absent, empty, or an earlier build whose list names everything in
/// it (or, with `legacy_ok`, an earlier build without a list).
fn ensure_own_build(dest: &Path, legacy_ok: bool) -> Result<()> {
    let meta = match fs::symlink_metadata(dest) {
        Err(_) => return Ok(()),
        Ok(m) => m,
    };
    if !meta.is_dir() {
        return Err(refuse_build(
            dest,
            "it exists and is not a directory".into(),
        ));
    }
    let empty = fs::read_dir(dest)
        .map_err(|e| Error::io(dest, e))?
        .next()
        .is_none();
    if empty {
        return Ok(());
    }
    match Manifest::read(dest, BUILD_MARKER)? {
        Found::Listed(list) => {
            let foreign = list.foreign(dest, BUILD_MARKER)?;
            if foreign.is_empty() {
                Ok(())
            } else {
                Err(refuse_build(
                    dest,
                    format!(
                        "it holds files that rlbook did not build ({}); move them away or choose a new or empty directory",
                        manifest::describe(&foreign)
                    ),
                ))
            }
        }
        _ if legacy_ok => Ok(()),
        Found::Unlisted => Err(refuse_build(
            dest,
            format!(
                "it is a build of an older rlbook, whose {BUILD_MARKER} does not list its files, so files added to it cannot be told apart; remove it or choose a new or empty directory"
            ),
        )),
        Found::Absent => Err(refuse_build(
            dest,
            format!(
                "it holds files that rlbook did not build (no {BUILD_MARKER}); choose a new or empty directory"
            ),
        )),
    }
}

/// `path` made absolute with `..`, `.` and symbolic links resolved, for a path that need not
/// exist: its deepest existing ancestor is resolved and the rest appended.
fn resolve_without_creating(path: &Path) -> Result<PathBuf> {
    let abs = std::path::absolute(path).map_err(|e| Error::io(path, e))?;
    let mut rest = Vec::new();
    let mut at = abs.as_path();
    loop {
        match at.canonicalize() {
            Ok(full) => {
                let mut full = full;
                for part in rest.iter().rev() {
                    match part {
                        std::path::Component::ParentDir => {
                            full.pop();
                        }
                        std::path::Component::CurDir => {}
                        c => full.push(c),
                    }
                }
                return Ok(full);
            }
            Err(e) => {
                let (Some(parent), Some(last)) = (at.parent(), at.components().next_back()) else {
                    return Err(Error::io(path, e));
                };
                rest.push(last);
                at = parent;
            }
        }
    }
}

/// Writes `bytes` to `path` whole or not at all, holding the lock on its directory (see
/// [`DirLock::write_file`]).
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<PathBuf> {
    let (dir, name) = split(path)?;
    DirLock::acquire(&dir)?.write_file(&name, bytes)
}

/// The text of the regular file `path`. Anything else there (a FIFO, a device, a socket, a
/// directory) is refused at once with [`manifest::not_regular`] instead of being read: the file
/// is opened without blocking, so a FIFO with no writer cannot hang a reader that holds a lock.
/// A missing file is the `NotFound` error, as from [`fs::read_to_string`].
pub fn read_regular(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_regular_bytes(path)?).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        )
    })
}

/// The bytes of the regular file `path`, refusing anything else as [`read_regular`] does: for
/// readers that compare files byte for byte, whatever their encoding.
pub fn read_regular_bytes(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut opts = OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(rustix::fs::OFlags::NONBLOCK.bits() as i32);
    }
    // Told by what it is before it is opened: a socket cannot be opened at all, and opening
    // a device can act on it. The open file is checked again, in case the name was replaced.
    if !fs::metadata(path)?.is_file() {
        return Err(manifest::not_regular());
    }
    let mut f = opts.open(path)?;
    if !f.metadata()?.is_file() {
        return Err(manifest::not_regular());
    }
    let mut bytes = Vec::new();
    f.read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// Creates `path` (which must not exist) with `bytes` and syncs it to disk: for files inside a
/// staging directory, which becomes visible only as a whole.
pub fn write_synced(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    f.write_all(bytes).map_err(|e| Error::io(path, e))?;
    f.sync_all().map_err(|e| Error::io(path, e))
}

/// Creates `path` (which must not exist) with everything `from` reads and syncs it to disk, as
/// [`write_synced`] does for bytes in memory.
pub fn write_synced_from(path: &Path, mut from: impl std::io::Read) -> Result<()> {
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    std::io::copy(&mut from, &mut f).map_err(|e| Error::io(path, e))?;
    f.sync_all().map_err(|e| Error::io(path, e))
}

/// The directory and file name of `path`, the directory made explicit (`.` for a bare name).
fn split(path: &Path) -> Result<(PathBuf, String)> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| Error::io(path, std::io::Error::other("not a file name")))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((dir, name.to_string()))
}

/// A name for [`DirLock`]'s operations must be one plain path component that is not itself
/// one of the temporary names (which recovery would remove).
fn check_name(name: &str) -> Result<()> {
    let plain = !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains(['/', '\\'])
        && !name.starts_with(TEMP_PREFIX);
    if plain {
        Ok(())
    } else {
        Err(Error::io(
            name,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a plain file name"),
        ))
    }
}

/// A suffix no other writer uses at the same time: the process id and a per-process counter
/// (the lock rules out other writers in the same directory, the counter repeated use).
fn suffix() -> String {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    format!(
        "{:x}.{:x}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

fn remove_any(path: &Path) -> Result<()> {
    let meta = fs::symlink_metadata(path).map_err(|e| Error::io(path, e))?;
    let r = if meta.is_dir() {
        fs::remove_dir_all(path)
    } else {
        fs::remove_file(path)
    };
    r.map_err(|e| Error::io(path, e))
}

/// Syncs every file and directory under `dir`, and `dir` itself.
pub fn sync_tree(dir: &Path) -> Result<()> {
    for e in fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let e = e.map_err(|e| Error::io(dir, e))?;
        let p = e.path();
        let kind = e.file_type().map_err(|e| Error::io(&p, e))?;
        if kind.is_dir() {
            sync_tree(&p)?;
        } else if kind.is_file() {
            File::open(&p)
                .and_then(|f| f.sync_all())
                .map_err(|e| Error::io(&p, e))?;
        }
    }
    sync_dir(dir)
}

/// Makes the names in `dir` durable (a rename is on disk once its directory is synced).
fn sync_dir(dir: &Path) -> Result<()> {
    #[cfg(unix)]
    File::open(dir)
        .and_then(|f| f.sync_all())
        .map_err(|e| Error::io(dir, e))?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// The handle whose lock guards `dir`: the directory itself where it can be opened as a file.
fn lock_handle(dir: &Path) -> Result<File> {
    #[cfg(unix)]
    let handle = File::open(dir);
    #[cfg(not(unix))]
    let handle = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(dir.join(".rlbook.lock"));
    handle.map_err(|e| Error::io(dir, e))
}

/// Swaps the names `a` and `b` in one step.
#[cfg(any(target_os = "linux", target_os = "android"))]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).map_err(std::io::Error::from)
}

/// Swaps the names `a` and `b` in one step (not available here: the caller falls back).
#[cfg(not(any(target_os = "linux", target_os = "android")))]
fn exchange(_a: &Path, _b: &Path) -> std::io::Result<()> {
    Err(std::io::ErrorKind::Unsupported.into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        v.sort();
        v
    }

    fn fill(dir: &Path, tag: &str) {
        fs::write(dir.join("a.txt"), tag).unwrap();
        fs::create_dir(dir.join("sub")).unwrap();
        fs::write(dir.join("sub/b.txt"), tag).unwrap();
    }

    #[test]
    fn a_directory_is_replaced_whole_and_nothing_is_left_beside_it() {
        let tmp = tempfile::tempdir().unwrap();
        let lock = DirLock::acquire(tmp.path()).unwrap();
        for tag in ["one", "two"] {
            let s = lock.stage_dir("r").unwrap();
            fill(s.path(), tag);
            lock.replace_dir(s).unwrap();
            assert_eq!(
                fs::read_to_string(tmp.path().join("r/sub/b.txt")).unwrap(),
                tag
            );
        }
        assert_eq!(names(tmp.path()), ["r"]);
    }

    #[test]
    fn a_staging_directory_dropped_unused_is_removed() {
        let tmp = tempfile::tempdir().unwrap();
        let lock = DirLock::acquire(tmp.path()).unwrap();
        let s = lock.stage_dir("r").unwrap();
        fill(s.path(), "x");
        drop(s);
        assert!(names(tmp.path()).is_empty());
    }

    #[test]
    fn recovery_removes_leftovers_and_restores_an_old_copy_moved_aside() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        // What writers killed at each point leave: a temporary file, a staging directory, an
        // old copy whose replacement is in place, and one whose replacement never arrived.
        fs::write(d.join(".rlbook-tmp-timings.json-1.0"), "{").unwrap();
        fs::create_dir(d.join(".rlbook-new-13.5-1.1")).unwrap();
        fs::create_dir(d.join("13.6.2")).unwrap();
        fs::create_dir(d.join(".rlbook-old-13.6.2-2.0")).unwrap();
        fs::create_dir(d.join(".rlbook-old-13.8.2-ppo-3.0")).unwrap();
        fs::write(d.join(".rlbook-old-13.8.2-ppo-3.0/summary.json"), "old").unwrap();
        // What rlbook did not write stays.
        fs::write(d.join(".mine"), "keep").unwrap();
        fs::create_dir(d.join(".staging-notours")).unwrap();
        drop(DirLock::acquire(d).unwrap());
        assert_eq!(
            names(d),
            [".mine", ".staging-notours", "13.6.2", "13.8.2-ppo"]
        );
        assert_eq!(
            fs::read_to_string(d.join("13.8.2-ppo/summary.json")).unwrap(),
            "old"
        );
    }

    #[test]
    fn a_file_is_written_whole_and_replaced() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("t.json");
        write_file_atomically(&p, b"1").unwrap();
        write_file_atomically(&p, b"22").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"22");
        assert_eq!(names(tmp.path()), ["t.json"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_at_once_not_read() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("t.json");
        rustix::fs::mkfifoat(rustix::fs::CWD, &p, rustix::fs::Mode::from_raw_mode(0o600)).unwrap();
        let e = read_regular(&p).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        fs::write(tmp.path().join("u.json"), "{}").unwrap();
        assert_eq!(read_regular(&tmp.path().join("u.json")).unwrap(), "{}");
        assert_eq!(
            read_regular(&tmp.path().join("absent")).unwrap_err().kind(),
            std::io::ErrorKind::NotFound
        );
    }

    /// A socket cannot even be opened (the open fails with "no such device or address"), and
    /// opening a device can act on it: both are refused by what they are, before any open.
    #[cfg(unix)]
    #[test]
    fn a_socket_a_device_and_a_directory_are_refused_as_not_regular() {
        let tmp = tempfile::tempdir().unwrap();
        let socket = tmp.path().join("s.json");
        let _listener = std::os::unix::net::UnixListener::bind(&socket).unwrap();
        for p in [socket.as_path(), Path::new("/dev/null"), tmp.path()] {
            let e = read_regular(p).unwrap_err();
            assert!(
                e.to_string().contains("not a regular file"),
                "{}: {e}",
                p.display()
            );
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_writer_waits_for_readers_and_readers_for_a_writer() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b) = (
            ReadLock::acquire(tmp.path()).unwrap(),
            ReadLock::acquire(tmp.path()).unwrap(),
        );
        let (tx, rx) = std::sync::mpsc::channel();
        let dir = tmp.path().to_path_buf();
        let t = std::thread::spawn(move || {
            let w = DirLock::acquire(&dir).unwrap();
            tx.send(()).unwrap();
            std::thread::sleep(std::time::Duration::from_millis(300));
            drop(w);
        });
        let wait = std::time::Duration::from_millis(200);
        assert!(rx.recv_timeout(wait).is_err());
        drop(a);
        assert!(rx.recv_timeout(wait).is_err());
        drop(b);
        rx.recv_timeout(std::time::Duration::from_secs(10)).unwrap();
        // The writer holds its lock for a while: a reader that comes now waits for it.
        let start = std::time::Instant::now();
        drop(ReadLock::acquire(tmp.path()).unwrap());
        assert!(start.elapsed() >= std::time::Duration::from_millis(100));
        t.join().unwrap();
        assert!(
            ReadLock::acquire(&tmp.path().join("absent")).is_ok()
                && !tmp.path().join("absent").exists()
        );
    }

    #[test]
    fn a_dead_scratch_directory_is_swept_and_a_live_one_kept() {
        let tmp = tempfile::tempdir().unwrap();
        let live = Scratch::create(tmp.path()).unwrap();
        fs::write(live.path().join("x"), "x").unwrap();
        // What a killed check leaves: a scratch directory nobody holds.
        fs::create_dir_all(tmp.path().join(".rlbook-scratch-dead/work")).unwrap();
        fs::create_dir(tmp.path().join(".rlbook-scratchy-theirs")).unwrap();
        let other = Scratch::create(tmp.path()).unwrap();
        assert!(live.path().join("x").is_file());
        assert!(!tmp.path().join(".rlbook-scratch-dead").exists());
        drop((live, other));
        assert_eq!(names(tmp.path()), [".rlbook-scratchy-theirs"]);
    }

    #[test]
    fn names_that_are_not_plain_are_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let lock = DirLock::acquire(tmp.path()).unwrap();
        for bad in ["", ".", "..", "a/b", ".rlbook-new-x"] {
            assert!(lock.write_file(bad, b"x").is_err(), "{bad:?}");
            assert!(lock.stage_dir(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn a_second_writer_waits_for_the_first() {
        let tmp = tempfile::tempdir().unwrap();
        let first = DirLock::acquire(tmp.path()).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let dir = tmp.path().to_path_buf();
        let t = std::thread::spawn(move || {
            let _second = DirLock::acquire(&dir).unwrap();
            tx.send(()).unwrap();
        });
        // The second acquisition cannot finish while the first lock is held.
        assert!(
            rx.recv_timeout(std::time::Duration::from_millis(200))
                .is_err()
        );
        drop(first);
        rx.recv_timeout(std::time::Duration::from_secs(10)).unwrap();
        t.join().unwrap();
    }
}
