//! Every file a drivecycle front end writes goes through this crate, so every output follows
//! one set of rules (docs/outputs.md):
//!
//! - `-` is stdout.
//! - A path that exists and is not a regular file (a device, FIFO, socket, or a symlink to one)
//!   is opened and written through, never renamed over: `--out /dev/null` leaves /dev/null a
//!   device. A symlink to a regular file replaces that file, not the link.
//! - A regular file (or a new one) is written whole or not at all: into a temporary file beside
//!   it, then renamed over it. It gets the mode a plain `open` gives (0666 less the umask), or
//!   keeps the mode of the file it replaces.
//! - A file that is one of the command's inputs (same device and inode) is never written.
//! - Temporary files and staging folders are removed on SIGINT and SIGTERM.

use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

use anyhow::{bail, Context};

/// Temporary files and staging folders not yet in place: removed on a signal.
static PENDING: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());
/// Held while a staging folder is swapped in, so that a signal waits for the swap to finish.
static SWAP: Mutex<()> = Mutex::new(());
/// (device, inode) of every input of this command, with the path it was named by.
static INPUTS: Mutex<Vec<(u64, u64, PathBuf)>> = Mutex::new(Vec::new());
/// Tells the temporary files of one process apart.
static COUNTER: AtomicU64 = AtomicU64::new(0);

fn locked<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic elsewhere must not stop the clean-up.
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// On SIGINT or SIGTERM: remove every pending temporary file and staging folder, then end as
/// the signal would have (so a parent sees "killed by SIGTERM").
pub fn clean_up_on_signals() -> anyhow::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
        .context("installing the SIGINT/SIGTERM handler")?;
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let _swap = locked(&SWAP);
            let pending = std::mem::take(&mut *locked(&PENDING));
            for p in pending.iter().rev() {
                remove_path(p);
            }
            let _ = signal_hook::low_level::emulate_default_handler(sig);
            std::process::exit(128 + sig);
        }
    });
    Ok(())
}

fn remove_path(p: &Path) {
    match fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => {
            let _ = fs::remove_dir_all(p);
        }
        Ok(_) => {
            let _ = fs::remove_file(p);
        }
        Err(_) => {}
    }
}

fn register(p: &Path) {
    locked(&PENDING).insert(p.to_path_buf());
}

fn unregister(p: &Path) {
    locked(&PENDING).remove(p);
}

/// Refuses, before anything is read, any output that is the same file as an input (by device
/// and inode, so also through links), and remembers the inputs so that outputs whose names are
/// known only later (traces in an output folder) are refused too. Inputs that do not exist
/// (bundled cycle names) are skipped; `-` outputs are stdout.
pub fn guard<'a>(
    inputs: impl IntoIterator<Item = &'a Path>,
    outputs: impl IntoIterator<Item = &'a Path>,
) -> anyhow::Result<()> {
    {
        let mut known = locked(&INPUTS);
        for p in inputs {
            if let Ok(m) = fs::metadata(p) {
                if !m.is_dir() {
                    known.push((m.dev(), m.ino(), p.to_path_buf()));
                }
            }
        }
    }
    for o in outputs {
        refuse_input(o)?;
    }
    Ok(())
}

fn refuse_input(path: &Path) -> anyhow::Result<()> {
    if is_stdout(path) {
        return Ok(());
    }
    if let Ok(m) = fs::metadata(path) {
        if let Some((_, _, input)) = locked(&INPUTS)
            .iter()
            .find(|(dev, ino, _)| *dev == m.dev() && *ino == m.ino())
        {
            bail!(
                "refusing to write {}: it is the input {} (choose another output)",
                path.display(),
                input.display()
            );
        }
    }
    Ok(())
}

/// True for `-`, which names stdout.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// True for an existing device, FIFO or socket (through links): a stream to write into, which
/// has no folder of its own to put files beside.
pub fn is_stream(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// Where the bytes for one output go.
enum Target {
    Stdout,
    /// An existing device, FIFO, socket or symlink to one: opened and written through.
    Through(PathBuf),
    /// A regular file, or none yet: a temporary file beside it, renamed over it.
    Replace {
        path: PathBuf,
        mode: Option<u32>,
    },
}

fn target(path: &Path) -> anyhow::Result<Target> {
    if is_stdout(path) {
        return Ok(Target::Stdout);
    }
    refuse_input(path)?;
    let meta = match fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Ok(Target::Replace {
                path: path.to_path_buf(),
                mode: None,
            })
        }
        Err(e) => return Err(e).with_context(|| format!("looking at {}", path.display())),
    };
    if meta.is_dir() {
        bail!("{} is a directory, not a file to write", path.display());
    }
    if meta.is_file() {
        return Ok(Target::Replace {
            path: path.to_path_buf(),
            mode: Some(meta.permissions().mode() & 0o777),
        });
    }
    if meta.file_type().is_symlink() {
        // A link to a plain file replaces that file and keeps the link; a link into /proc or
        // /dev (`/dev/stdout`) is written through, since its target may be a shell's
        // redirection that renaming would cut off.
        if let Ok(real) = fs::canonicalize(path) {
            if real.is_dir() {
                bail!("{} is a directory, not a file to write", path.display());
            }
            let special = real.starts_with("/proc") || real.starts_with("/dev");
            if let (false, Ok(m)) = (special, fs::metadata(&real)) {
                if m.is_file() {
                    return Ok(Target::Replace {
                        path: real,
                        mode: Some(m.permissions().mode() & 0o777),
                    });
                }
            }
        }
    }
    Ok(Target::Through(path.to_path_buf()))
}

fn open_through(path: &Path) -> anyhow::Result<File> {
    OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(path)
        .with_context(|| format!("opening {} to write to it", path.display()))
}

/// A temporary file beside its target; removed when dropped unless persisted.
struct TempFile {
    path: PathBuf,
    file: File,
}

impl TempFile {
    /// A new file `.<name>.<pid>.<n>.tmp` in the target's folder, created with mode 0666 so
    /// that the umask applies as it does to any new file, then given `mode` if one is asked.
    fn beside(target: &Path, mode: Option<u32>) -> anyhow::Result<TempFile> {
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let name = target
            .file_name()
            .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
        loop {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let path = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
            // Registered before it exists, so that a signal between the two still removes it.
            register(&path);
            match OpenOptions::new()
                .read(true)
                .write(true)
                .create_new(true)
                .mode(0o666)
                .open(&path)
            {
                Ok(file) => {
                    let t = TempFile { path, file };
                    if let Some(mode) = mode {
                        t.file
                            .set_permissions(fs::Permissions::from_mode(mode))
                            .with_context(|| format!("setting the mode of {}", t.path.display()))?;
                    }
                    return Ok(t);
                }
                Err(e) => {
                    unregister(&path);
                    if e.kind() != io::ErrorKind::AlreadyExists {
                        return Err(e).with_context(|| {
                            format!("creating a temporary file in {}", dir.display())
                        });
                    }
                }
            }
        }
    }

    fn persist(self, to: &Path) -> anyhow::Result<()> {
        fs::rename(&self.path, to).with_context(|| format!("writing {}", to.display()))?;
        unregister(&self.path);
        std::mem::forget(self);
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = fs::remove_file(&self.path);
        unregister(&self.path);
    }
}

/// Writes `path` with what `fill` writes, by the rules of this module; on any error no
/// regular file is left half-written.
pub fn write_file(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    match target(path)? {
        Target::Stdout => {
            let mut w = io::BufWriter::new(io::stdout().lock());
            fill(&mut w).context("writing to stdout")?;
            w.flush().context("writing to stdout")
        }
        Target::Through(p) => {
            let mut w = io::BufWriter::new(open_through(&p)?);
            fill(&mut w).with_context(|| format!("writing {}", p.display()))?;
            w.flush()
                .with_context(|| format!("writing {}", p.display()))
        }
        Target::Replace { .. } => prepare(path, fill)?.commit(),
    }
}

/// An output written but not yet in place: [`Pending::commit`] puts it there, dropping it
/// leaves nothing. Lets a command write two files both or neither.
pub struct Pending {
    inner: PendingKind,
}

enum PendingKind {
    Temp {
        tmp: TempFile,
        to: PathBuf,
    },
    Bytes {
        bytes: Vec<u8>,
        to: Target,
    },
    /// A spooled output bound for stdout or a device: copied there on commit.
    Copy {
        tmp: TempFile,
        to: Target,
    },
}

impl Write for Spool {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.tmp.file.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.tmp.file.flush()
    }
}

/// An output written piece by piece, in bounded memory, before it is known where it goes (a
/// file's tracks are named once the file is read): into a temporary file in the folder of
/// `near` (so that putting it in place is a rename), or in the system's temporary folder when
/// `near` is stdout or not a regular file.
pub struct Spool {
    tmp: TempFile,
}

impl Spool {
    /// A new, empty spool for an output that will go to `near` or beside it.
    pub fn new(near: &Path) -> anyhow::Result<Spool> {
        let tmp = match target(near)? {
            Target::Replace { path, .. } => TempFile::beside(&path, None)?,
            _ => TempFile::beside(&std::env::temp_dir().join("drivecycle-out"), None)?,
        };
        Ok(Spool { tmp })
    }

    /// The output, written, to be put at `to` by [`Pending::commit`].
    pub fn into_pending(mut self, to: &Path) -> anyhow::Result<Pending> {
        let inner = match target(to)? {
            // Spooled in another folder (`to` is not where the spool was made for): copied
            // beside `to` first, so that putting it in place stays a rename.
            Target::Replace { path, mode } if self.tmp.path.parent() != path.parent() => {
                use std::io::Seek;
                let mut tmp = TempFile::beside(&path, mode)?;
                self.tmp
                    .file
                    .rewind()
                    .and_then(|_| io::copy(&mut self.tmp.file, &mut tmp.file))
                    .with_context(|| format!("writing {}", path.display()))?;
                PendingKind::Temp { tmp, to: path }
            }
            Target::Replace { path, mode } => {
                if let Some(mode) = mode {
                    self.tmp
                        .file
                        .set_permissions(fs::Permissions::from_mode(mode))
                        .with_context(|| format!("setting the mode of {}", path.display()))?;
                }
                PendingKind::Temp {
                    tmp: self.tmp,
                    to: path,
                }
            }
            to => PendingKind::Copy { tmp: self.tmp, to },
        };
        Ok(Pending { inner })
    }
}

/// Writes what `fill` writes where `path` will get it, without putting it in place yet.
pub fn prepare(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> anyhow::Result<Pending> {
    let inner = match target(path)? {
        Target::Replace { path: to, mode } => {
            let mut tmp = TempFile::beside(&to, mode)?;
            {
                let mut w = io::BufWriter::new(&mut tmp.file);
                fill(&mut w).with_context(|| format!("writing {}", to.display()))?;
                w.flush()
                    .with_context(|| format!("writing {}", to.display()))?;
            }
            PendingKind::Temp { tmp, to }
        }
        // A device or a pipe cannot be put in place later: its bytes wait in memory.
        to => {
            let mut bytes = Vec::new();
            fill(&mut bytes).with_context(|| format!("writing {}", path.display()))?;
            PendingKind::Bytes { bytes, to }
        }
    };
    Ok(Pending { inner })
}

/// Puts every output in place, in order; the first that fails stops the rest, whose
/// temporary files go as they drop.
pub fn commit_all(pending: impl IntoIterator<Item = Pending>) -> anyhow::Result<()> {
    for p in pending {
        p.commit()?;
    }
    Ok(())
}

impl Pending {
    /// Puts the output in place.
    pub fn commit(self) -> anyhow::Result<()> {
        match self.inner {
            PendingKind::Temp { tmp, to } => tmp.persist(&to),
            PendingKind::Bytes { bytes, to } => match to {
                Target::Stdout => {
                    let mut o = io::stdout().lock();
                    o.write_all(&bytes).context("writing to stdout")?;
                    o.flush().context("writing to stdout")
                }
                Target::Through(p) | Target::Replace { path: p, .. } => open_through(&p)?
                    .write_all(&bytes)
                    .with_context(|| format!("writing {}", p.display())),
            },
            PendingKind::Copy { mut tmp, to } => {
                use std::io::Seek;
                tmp.file
                    .rewind()
                    .with_context(|| format!("reading back {}", tmp.path.display()))?;
                match to {
                    Target::Stdout => {
                        let mut o = io::stdout().lock();
                        io::copy(&mut tmp.file, &mut o).context("writing to stdout")?;
                        o.flush().context("writing to stdout")
                    }
                    Target::Through(p) | Target::Replace { path: p, .. } => {
                        io::copy(&mut tmp.file, &mut open_through(&p)?)
                            .with_context(|| format!("writing {}", p.display()))
                            .map(drop)
                    }
                }
            }
        }
    }
}

/// An exclusive lock on `.<DIR>.lock` beside a results folder, held while the value lives.
/// The lock file stays: removing it would let a later run lock a different file than a waiting
/// one.
pub struct DirLock {
    _file: File,
}

impl DirLock {
    /// Takes the lock of `dir`, or says that another drivecycle holds it.
    pub fn take(dir: &Path) -> anyhow::Result<DirLock> {
        let path = beside(dir, "lock")?;
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        }
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o666)
            .open(&path)
            .with_context(|| format!("opening the lock file {}", path.display()))?;
        // flock(2) directly: std's File::try_lock needs Rust 1.89, the workspace supports 1.85.
        use std::os::fd::AsRawFd;
        // SAFETY: the descriptor is open for as long as `file` lives; flock reads nothing else.
        let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if r == 0 {
            return Ok(DirLock { _file: file });
        }
        let e = io::Error::last_os_error();
        if e.kind() == io::ErrorKind::WouldBlock {
            bail!(
                "{} is in use by another drivecycle run or report (lock {} is held); wait for \
                 it to finish or choose another folder",
                dir.display(),
                path.display()
            );
        }
        Err(e).with_context(|| format!("locking {}", path.display()))
    }
}

/// `parent/.<name>.<what>` for a folder `parent/name`.
fn beside(dir: &Path, what: &str) -> anyhow::Result<PathBuf> {
    let name = dir.file_name().with_context(|| {
        format!(
            "{} does not name a folder; give it a name (`-o out`), since the folder is \
                 replaced whole",
            dir.display()
        )
    })?;
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Ok(parent.join(format!(".{}.{what}", name.to_string_lossy())))
}

/// A folder a run writes into beside its results folder (same file system), swapped in whole at
/// the end. Removed when dropped, or on a signal, unless swapped in.
pub struct Staging {
    path: PathBuf,
}

impl Staging {
    /// A new, empty staging folder beside `dir`, with the mode of `dir` when it exists.
    pub fn beside(dir: &Path) -> anyhow::Result<Staging> {
        let path = beside(dir, &format!("staging-{}", std::process::id()))?;
        register(&path);
        let s = Staging { path };
        if fs::symlink_metadata(&s.path).is_ok() {
            // A leftover of a process with the same id that was killed outright.
            fs::remove_dir_all(&s.path)
                .with_context(|| format!("removing the stale {}", s.path.display()))?;
        }
        fs::create_dir_all(&s.path).with_context(|| format!("creating {}", s.path.display()))?;
        if let Ok(m) = fs::metadata(dir) {
            fs::set_permissions(&s.path, m.permissions())
                .with_context(|| format!("setting the mode of {}", s.path.display()))?;
        }
        Ok(s)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Makes `dir` what the staging folder holds, plus every file of `dir` that `keep` accepts
    /// (relative paths; the user's own files), in one step. The kept files are hard links of
    /// the originals, so nothing is copied and nothing of the user's is lost if this fails part
    /// way. A name the run wrote that `dir` also holds and `keep` accepts is refused before
    /// anything changes. Files that appear in `dir` while the run goes on are left, with a
    /// warning, in the old folder beside it.
    pub fn swap_into(self, dir: &Path, keep: &dyn Fn(&Path) -> bool) -> anyhow::Result<()> {
        let mut linked: BTreeSet<PathBuf> = BTreeSet::new();
        if dir.is_dir() {
            link_kept(dir, &self.path, Path::new(""), keep, &mut linked)?;
        }
        let old = {
            let _swap = locked(&SWAP);
            let old = if dir.is_dir() {
                exchange(&self.path, dir)?;
                Some(self.path.clone())
            } else {
                fs::rename(&self.path, dir).with_context(|| {
                    format!("moving {} to {}", self.path.display(), dir.display())
                })?;
                None
            };
            unregister(&self.path);
            old
        };
        std::mem::forget(self);
        // What the old folder held: the previous run's files (listed in its manifest, which is
        // what `keep` refused) and the links of the user's files, all now in `dir`. Anything
        // else appeared during the run and is left in place, named.
        if let Some(old) = old {
            let left = remove_old(&old, &old, keep, &linked);
            if left.is_empty() {
                let _ = fs::remove_dir_all(&old);
            } else {
                eprintln!(
                    "warning: {} holds files that appeared in {} during the run; left there: {}",
                    old.display(),
                    dir.display(),
                    left.join(", ")
                );
            }
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.path);
        unregister(&self.path);
    }
}

/// Hard-links every kept file of `from/rel` into `to/rel`; refuses a kept file whose name the
/// run also wrote.
fn link_kept(
    from: &Path,
    to: &Path,
    rel: &Path,
    keep: &dyn Fn(&Path) -> bool,
    linked: &mut BTreeSet<PathBuf>,
) -> anyhow::Result<()> {
    let dir = from.join(rel);
    for e in fs::read_dir(&dir).with_context(|| format!("listing {}", dir.display()))? {
        let e = e.with_context(|| format!("listing {}", dir.display()))?;
        let r = rel.join(e.file_name());
        let ft = e
            .file_type()
            .with_context(|| format!("looking at {}", e.path().display()))?;
        let dest = to.join(&r);
        if ft.is_dir() {
            if fs::symlink_metadata(&dest).is_err() {
                fs::create_dir(&dest).with_context(|| format!("creating {}", dest.display()))?;
                if let Ok(m) = e.metadata() {
                    let _ = fs::set_permissions(&dest, m.permissions());
                }
            }
            link_kept(from, to, &r, keep, linked)?;
        } else if keep(&r) {
            if fs::symlink_metadata(&dest).is_ok() {
                bail!(
                    "{} is not a file of an earlier drivecycle run (no run.json there lists \
                     it), and this run would write a file of that name; move it or choose \
                     another output folder",
                    e.path().display()
                );
            }
            fs::hard_link(e.path(), &dest)
                .with_context(|| format!("keeping {} in the new results", e.path().display()))?;
            linked.insert(r);
        }
    }
    Ok(())
}

/// Swaps two folders in one step (Linux `renameat2(RENAME_EXCHANGE)`); elsewhere, or on a file
/// system without it, two renames while signals wait.
fn exchange(a: &Path, b: &Path) -> anyhow::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let ca = std::ffi::CString::new(a.as_os_str().as_bytes())?;
        let cb = std::ffi::CString::new(b.as_os_str().as_bytes())?;
        // SAFETY: both are valid NUL-terminated paths; the call reads nothing else.
        let r = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                ca.as_ptr(),
                libc::AT_FDCWD,
                cb.as_ptr(),
                libc::RENAME_EXCHANGE,
            )
        };
        if r == 0 {
            return Ok(());
        }
        let e = io::Error::last_os_error();
        if !matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS)) {
            return Err(e)
                .with_context(|| format!("swapping {} into {}", a.display(), b.display()));
        }
    }
    let aside = a.with_extension("old");
    fs::rename(b, &aside).with_context(|| format!("moving {} aside", b.display()))?;
    if let Err(e) = fs::rename(a, b) {
        let _ = fs::rename(&aside, b);
        return Err(e).with_context(|| format!("moving {} to {}", a.display(), b.display()));
    }
    fs::rename(&aside, a).with_context(|| format!("moving {} to {}", aside.display(), a.display()))
}

/// Removes from the old folder the files of the previous run and the user's files that were
/// linked into the new one; returns the paths of anything else, which stays.
fn remove_old(
    root: &Path,
    dir: &Path,
    keep: &dyn Fn(&Path) -> bool,
    linked: &BTreeSet<PathBuf>,
) -> Vec<String> {
    let mut left = Vec::new();
    let Ok(rd) = fs::read_dir(dir) else {
        return left;
    };
    for e in rd.flatten() {
        let p = e.path();
        let rel = p.strip_prefix(root).unwrap_or(&p).to_path_buf();
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            left.extend(remove_old(root, &p, keep, linked));
        } else if !keep(&rel) || linked.contains(&rel) {
            let _ = fs::remove_file(&p);
        } else {
            left.push(rel.display().to_string());
        }
    }
    left
}

/// Writes `bytes` into `path` (see [`write_file`]): for files a library encoded whole.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_file(path, |w| Ok(w.write_all(bytes)?))
}

/// [`prepare`] for bytes encoded whole.
pub fn prepare_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<Pending> {
    prepare(path, |w| Ok(w.write_all(bytes)?))
}

/// Serialises `value` as pretty JSON into `path` (see [`write_file`]).
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    write_file(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value)?;
        writeln!(w)?;
        Ok(())
    })
}

/// [`prepare`] for pretty JSON.
pub fn prepare_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<Pending> {
    prepare(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value)?;
        writeln!(w)?;
        Ok(())
    })
}

/// A closed stdout (`drivecycle … | head`) is not an error.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
