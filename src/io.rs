//! Input and output helpers: the checked reader of every input file, the checks of
//! output paths, atomic file writes, atomic result folders, the CSV writer of the result
//! tables and the trajectory CSV of `flexcrank simulate`.
//!
//! - `open_input`, [`read_input`], [`read_input_to_string`]: every file the program
//!   reads (rig, experiment and study TOML, a CSV target, the result files that `report`
//!   and `merge` read back).
//! - `check_output_file`, `check_output_dir`: an output path checked before any work.
//! - `write_replacing`: one file, through a temporary name and a rename.
//! - `Staging`: a whole run written into a staging folder beside the target
//!   (`.<name>.staging-<pid>`), with a manifest (`manifest.txt`) listing every file of
//!   the run, then swapped in by two renames (target -> `.<name>.old-<pid>`, staging ->
//!   target) under the same lock the interrupt handler takes. An interrupted run leaves
//!   the previous complete results or the new complete ones; [`recover`] (run at the
//!   next start) finishes or undoes a swap that a SIGKILL cut short and sweeps stale
//!   temporary files. Files in the target that no run listed in its manifest (for
//!   example `results/rigs/*.csv` written by `simulate`) are carried over by hard link.
//! - [`install_interrupt_handler`]: on Ctrl-C (SIGINT, SIGTERM) every registered
//!   temporary path is removed before the process exits with code 130.
//!
//! # Input files
//!
//! An input file must be a regular file once its symlinks are followed (a FIFO, a
//! socket, a device such as `/dev/zero` or a folder is refused; a dangling symlink or a
//! symlink loop cannot be read) and no larger than a limit stated per kind:
//! `MAX_TOML_BYTES` (1 MiB) for rig, experiment and study files, `MAX_CSV_BYTES`
//! (256 MiB) for a CSV target, `MAX_RESULT_BYTES` (512 MiB) for a result file read
//! back. The type and size are checked before the file is opened, the file is opened
//! non-blocking (on Linux: a FIFO swapped in after the check does not block the open)
//! and checked again once open, and the read stops at the limit (a file that grows
//! while it is read is refused), so no input blocks the program or exhausts its memory.
//! The error ([`InputFileError`]) is one line: `FIELD = PATH: RULE`.
//!
//! # Output paths
//!
//! Checked before any work (`check_output_file` for `--out`, `check_output_dir` for
//! `--out-dir`); a refusal is one line `--out PATH: RULE` / `--out-dir PATH: RULE`:
//!
//! - Symlinks are followed, and the results are written where they point (the link
//!   stays a link). A dangling symlink and a symlink loop are refused, in the path
//!   itself and in the folders above it.
//! - `--out` must be a regular file if it exists: a folder, a FIFO, a socket or a device
//!   node (`/dev/null`) is refused, never replaced.
//! - `--out-dir` must be a folder if it exists, and not a mount point: the results are
//!   swapped in by renaming the folder, and a mount point cannot be renamed.
//! - The nearest existing folder above the path (where missing folders will be created,
//!   and where the temporary file or the staging folder goes) must be a folder that
//!   accepts new files (a probe file is created and removed: permission bits do not tell
//!   for root or on a read-only mount).
//!
//! `write_replacing` checks again when it writes: it follows a symlink and refuses to
//! rename over anything but a regular file.

use crate::mechanism::Trajectory;
use crate::rig::Rig;
use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Largest rig, experiment or study file (TOML) the program reads: 1 MiB (the presets
/// are a few KiB).
pub(crate) const MAX_TOML_BYTES: u64 = 1 << 20;

/// Largest CSV target the program reads: 256 MiB (millions of rows, more than the rig's
/// sample count can be within the 4 GiB memory limit; the rows beyond the rig's sample
/// count are counted, not stored).
pub(crate) const MAX_CSV_BYTES: u64 = 256 << 20;

/// Largest result file read back (`report` reads a results folder, `merge` the shards'
/// `manifest.json`, `runs.csv`, `trace.csv`): 512 MiB.
pub(crate) const MAX_RESULT_BYTES: u64 = 512 << 20;

/// Most symlinks followed in a row before a path is called a symlink loop (Linux's
/// limit).
const MAX_LINKS: usize = 40;

/// An input file that cannot be read: `FIELD = PATH: RULE`, one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field} = {value}: {rule}")]
pub struct InputFileError {
    /// The field or argument that named the file, as the user wrote it (`target.path`).
    pub field: String,
    /// The path as given.
    pub value: String,
    /// Why it cannot be read.
    pub rule: String,
}

/// An input file opened by [`open_input`]: a regular file read at most up to its limit
/// (reading past it is an error, for a file that grows after the check).
#[derive(Debug)]
pub(crate) struct InputFile {
    file: std::fs::File,
    read: u64,
    limit: u64,
    len: u64,
}

impl InputFile {
    /// The file's size when it was opened (bytes).
    pub(crate) fn len(&self) -> u64 {
        self.len
    }
}

impl std::io::Read for InputFile {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        // one byte beyond the limit tells a file that grew
        let room = (self.limit.saturating_add(1) - self.read).min(buf.len() as u64) as usize;
        let n = self.file.read(&mut buf[..room])?;
        self.read += n as u64;
        if self.read > self.limit {
            return Err(std::io::Error::other(format!(
                "grew beyond the limit of {} while being read",
                fmt_size(self.limit)
            )));
        }
        Ok(n)
    }
}

/// What a file type is, in words (`FIFO`, `character device`, ...).
pub(crate) fn file_kind(ft: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "FIFO";
        }
        if ft.is_socket() {
            return "socket";
        }
        if ft.is_char_device() {
            return "character device";
        }
        if ft.is_block_device() {
            return "block device";
        }
    }
    if ft.is_dir() {
        "folder"
    } else if ft.is_symlink() {
        "symlink"
    } else if ft.is_file() {
        "regular file"
    } else {
        "special file"
    }
}

/// A size in bytes, KiB, MiB or GiB (one decimal at most).
fn fmt_size(b: u64) -> String {
    const UNITS: [(u64, &str); 3] = [(1 << 30, "GiB"), (1 << 20, "MiB"), (1 << 10, "KiB")];
    for (unit, name) in UNITS {
        if b >= unit {
            let v = format!("{:.1}", b as f64 / unit as f64);
            return format!("{} {name}", v.strip_suffix(".0").unwrap_or(&v));
        }
    }
    format!("{b} bytes")
}

/// Open an input file for reading: it must be a regular file once its symlinks are
/// followed and at most `max_bytes` long (see the module documentation). `field` names
/// the file in the error (`target.path`, `rig`, ...). Nothing blocks: a FIFO is refused
/// before it is opened.
pub(crate) fn open_input(
    field: &str,
    path: &Path,
    max_bytes: u64,
) -> Result<InputFile, InputFileError> {
    let refuse = |rule: String| InputFileError {
        field: field.to_string(),
        value: path.display().to_string(),
        rule,
    };
    let check = |meta: &std::fs::Metadata| {
        if !meta.is_file() {
            return Err(refuse(format!(
                "must be a regular file, it is a {}",
                file_kind(&meta.file_type())
            )));
        }
        if meta.len() > max_bytes {
            return Err(refuse(format!(
                "is {}; the limit is {}",
                fmt_size(meta.len()),
                fmt_size(max_bytes)
            )));
        }
        Ok(())
    };
    let meta = std::fs::metadata(path).map_err(|e| match follow_links(path) {
        Err(rule) => refuse(format!("cannot be read: {rule}")),
        Ok(_) => refuse(format!("cannot be read: {e}")),
    })?;
    check(&meta)?;
    let mut options = std::fs::File::options();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(O_NONBLOCK);
    }
    let file = options
        .open(path)
        .map_err(|e| refuse(format!("cannot be read: {e}")))?;
    let meta = file
        .metadata()
        .map_err(|e| refuse(format!("cannot be read: {e}")))?;
    check(&meta)?;
    Ok(InputFile {
        file,
        read: 0,
        limit: max_bytes,
        len: meta.len(),
    })
}

/// `O_NONBLOCK` where its value is known without the `libc` crate (Linux on the usual
/// architectures); elsewhere 0, and the check before the open is what keeps a FIFO out.
#[cfg(unix)]
const O_NONBLOCK: i32 = if cfg!(all(
    target_os = "linux",
    any(
        target_arch = "x86_64",
        target_arch = "x86",
        target_arch = "aarch64",
        target_arch = "arm",
        target_arch = "riscv64",
        target_arch = "powerpc64",
        target_arch = "s390x",
        target_arch = "loongarch64"
    )
)) {
    0o4000
} else {
    0
};

/// The whole of an input file (`open_input`).
pub fn read_input(field: &str, path: &Path, max_bytes: u64) -> Result<Vec<u8>, InputFileError> {
    let mut file = open_input(field, path, max_bytes)?;
    let mut bytes = Vec::with_capacity(file.len() as usize);
    std::io::Read::read_to_end(&mut file, &mut bytes).map_err(|e| InputFileError {
        field: field.to_string(),
        value: path.display().to_string(),
        rule: format!("cannot be read: {e}"),
    })?;
    Ok(bytes)
}

/// The whole of an input text file (`open_input`), which must be UTF-8.
pub fn read_input_to_string(
    field: &str,
    path: &Path,
    max_bytes: u64,
) -> Result<String, InputFileError> {
    let bytes = read_input(field, path, max_bytes)?;
    String::from_utf8(bytes).map_err(|e| InputFileError {
        field: field.to_string(),
        value: path.display().to_string(),
        rule: format!(
            "is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ),
    })
}

/// Follow the symlinks of `path` itself (its last component, link after link): the path
/// they end at and its metadata (None: nothing there, and `path` is not a link). A
/// dangling symlink, a symlink loop and a path that cannot be looked up are errors (the
/// rule, in words).
fn follow_links(path: &Path) -> Result<(PathBuf, Option<std::fs::Metadata>), String> {
    let mut p = path.to_path_buf();
    for _ in 0..=MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = std::fs::read_link(&p).map_err(|e| format!("cannot be resolved: {e}"))?;
                p = match p.parent() {
                    Some(dir) => dir.join(to),
                    None => to,
                };
            }
            Ok(m) => return Ok((p, Some(m))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && p == path => {
                return Ok((p, None))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(format!(
                    "is a dangling symlink (its target {} does not exist)",
                    p.display()
                ))
            }
            Err(e) => return Err(format!("cannot be resolved: {e}")),
        }
    }
    Err(format!(
        "is a symlink loop (more than {MAX_LINKS} links in a row)"
    ))
}

/// Where results given as `path` go: `path` with its own symlinks followed (unchanged
/// when it is not a link). A dangling symlink or a loop is an error.
pub(crate) fn resolve_output(path: &Path) -> std::io::Result<PathBuf> {
    follow_links(path)
        .map(|(p, _)| p)
        .map_err(|rule| io_err(format!("{}: {rule}", path.display())))
}

/// Whether `path` (which exists) is a mount point: listed in `/proc/self/mountinfo`
/// (a bind mount of the same file system too), or a folder on another device than the
/// folder above it (only folders: on overlayfs a file reports its layer's device).
fn is_mount_point(path: &Path) -> bool {
    let Ok(canon) = std::fs::canonicalize(path) else {
        return false;
    };
    let Some(parent) = canon.parent() else {
        return true; // the root
    };
    #[cfg(unix)]
    if canon.is_dir() {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(a), Ok(b)) = (std::fs::metadata(&canon), std::fs::metadata(parent)) {
            if a.dev() != b.dev() {
                return true;
            }
        }
    }
    mount_points().contains(&canon)
}

/// The mount points of `/proc/self/mountinfo` (field 5, octal escapes undone); none
/// where there is no such file.
fn mount_points() -> Vec<PathBuf> {
    let Ok(text) = read_input_to_string("mountinfo", Path::new("/proc/self/mountinfo"), 64 << 20)
    else {
        return Vec::new();
    };
    text.lines()
        .filter_map(|l| l.split(' ').nth(4))
        .map(|m| PathBuf::from(unescape_octal(m)))
        .collect()
}

/// `\040` -> ` ` and the like (mountinfo's escapes of space, tab, newline, backslash).
fn unescape_octal(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let code = (b[i] == b'\\' && i + 4 <= b.len())
            .then(|| std::str::from_utf8(&b[i + 1..i + 4]).ok())
            .flatten()
            .and_then(|d| u8::from_str_radix(d, 8).ok());
        match code {
            Some(c) => {
                out.push(c);
                i += 4;
            }
            None => {
                out.push(b[i]);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Temporary paths (files and staging folders) that an interrupt must remove.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

fn register(p: &Path) {
    live().push(p.to_path_buf());
}

fn unregister(p: &Path) {
    live().retain(|q| q != p);
}

fn remove_path(p: &Path) {
    if p.is_dir() {
        let _ = std::fs::remove_dir_all(p);
    } else {
        let _ = std::fs::remove_file(p);
    }
}

fn drain(l: &mut Vec<PathBuf>) -> usize {
    let n = l.len();
    for p in l.drain(..) {
        remove_path(&p);
    }
    n
}

/// Install the Ctrl-C / SIGTERM handler: remove the registered temporary paths, then
/// exit with code 130. It holds the registry lock until the process ends, so a swap in
/// progress (`Staging::commit` takes the same lock) finishes first and no new one starts.
pub fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| {
        let mut guard = live();
        let n = drain(&mut guard);
        eprintln!("interrupted: removed {n} temporary path(s); the previous results are untouched");
        std::process::exit(130);
    });
}

/// Write `bytes` to `path` atomically, creating the parent folders first. See
/// [`write_replacing`].
pub(crate) fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    write_replacing(path, bytes)
}

/// Write `bytes` to `path` atomically in an existing folder: a uniquely named temporary
/// file beside it (`<name>.<pid>-<n>.tmp`, created new), flushed to disk, then renamed
/// onto `path`. An interrupted run leaves the old file or the complete new one, never a
/// truncated file; on error the temporary file is removed.
///
/// A symlink at `path` is followed (the file it points to is replaced, the link stays);
/// anything but a regular file at the end (a device node, a FIFO, a socket, a folder) is
/// an error and is left alone.
pub(crate) fn write_replacing(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let resolved = resolve_output(path)?;
    let path = resolved.as_path();
    if let Ok(m) = std::fs::symlink_metadata(path) {
        if !m.is_file() {
            return Err(io_err(format!(
                "{}: is a {}; only a regular file is replaced",
                path.display(),
                file_kind(&m.file_type())
            )));
        }
    }
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name")
    })?;
    let seq = SEQ.fetch_add(1, Ordering::Relaxed);
    let tmp_name = format!(
        "{}.{}-{seq}.tmp",
        name.to_string_lossy(),
        std::process::id()
    );
    let tmp = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp_name),
        _ => PathBuf::from(tmp_name),
    };
    register(&tmp);
    let result = (|| {
        let mut file = std::fs::File::options()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    unregister(&tmp);
    result
}

/// Column names of the trajectory CSV for a rig.
pub fn trajectory_header(rig: &Rig) -> Vec<String> {
    let n = rig.elastic_dofs();
    let names = |n: &[&str]| n.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let mut h = names(&["t", "theta1", "theta2", "x", "w_mid"]);
    h.extend((1..=n).map(|i| format!("q{i}")));
    h.extend(names(&["dtheta1", "dtheta2", "dx"]));
    h.extend((1..=n).map(|i| format!("dq{i}")));
    h.extend(names(&["lambda1", "lambda2", "lambda3"]));
    h.extend(names(&["slider_pin_fx", "slider_pin_fy", "drive_torque"]));
    h
}

/// The trajectory as CSV bytes (shortest round-trip decimal floats: deterministic).
pub fn trajectory_csv(rig: &Rig, traj: &Trajectory) -> Vec<u8> {
    let rows = trajectory_rows(traj).into_iter();
    csv_bytes(
        &trajectory_header(rig),
        rows.map(|row| row.iter().map(f64::to_string).collect()),
    )
}

/// CSV bytes of `header` and `rows` (fields quoted where needed), the one writer of the
/// result tables; their numbers are written in the shortest round-trip form.
pub(crate) fn csv_bytes<H: AsRef<[u8]>>(
    header: &[H],
    rows: impl Iterator<Item = Vec<String>>,
) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("in-memory write");
    for row in rows {
        w.write_record(row).expect("in-memory write");
    }
    w.into_inner().expect("in-memory flush")
}

/// The rows of [`trajectory_csv`] as numbers (one per sample, in the order of
/// [`trajectory_header`]): the CSV prints exactly these values (the Python bindings
/// hand them over as arrays).
pub fn trajectory_rows(traj: &Trajectory) -> Vec<Vec<f64>> {
    traj.samples
        .iter()
        .map(|s| {
            let mut row: Vec<f64> = vec![s.t, s.p[0], s.p[1], s.p[2], s.w_mid];
            row.extend_from_slice(&s.p[3..]);
            row.extend_from_slice(&s.v);
            row.extend_from_slice(&s.lambda);
            row.extend_from_slice(&s.slider_pin_force());
            row.push(s.drive_torque());
            row
        })
        .collect()
}

/// Name of the manifest inside a result folder: every file of the run, one per line.
pub(crate) const MANIFEST: &str = "manifest.txt";

fn io_err(msg: String) -> std::io::Error {
    std::io::Error::other(msg)
}

/// The target's file name (an absolute path is built first, so `.` and `..` work).
fn split_target(target: &Path) -> std::io::Result<(PathBuf, String)> {
    let abs = std::path::absolute(target)?;
    let abs = normalise(&abs);
    match (abs.parent(), abs.file_name()) {
        (Some(parent), Some(name)) => Ok((parent.to_path_buf(), name.to_string_lossy().into())),
        _ => Err(io_err(format!(
            "{} cannot be a result folder",
            target.display()
        ))),
    }
}

/// Drop `.` and resolve `..` lexically.
fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// The nearest existing folder above `path` (its parent, or further up where folders
/// are missing), its symlinks followed: it must be a folder that accepts new files.
/// Returns it; the error is the rule, naming the folder.
fn writable_ancestor(path: &Path) -> Result<PathBuf, String> {
    let abs =
        normalise(&std::path::absolute(path).map_err(|e| format!("cannot be resolved: {e}"))?);
    let mut dir = abs.as_path();
    loop {
        dir = match dir.parent() {
            Some(d) => d,
            None => return Err("no folder above it exists".into()),
        };
        // a lookup error (missing, not a folder, a loop further up) goes one level up,
        // where the entry that causes it is found and named
        if std::fs::symlink_metadata(dir).is_err() {
            continue;
        }
        let (end, meta) = follow_links(dir).map_err(|rule| format!("{} {rule}", dir.display()))?;
        return match meta {
            Some(m) if m.is_dir() => {
                if writable(&end) {
                    Ok(end)
                } else {
                    Err(format!("cannot create files in {}", dir.display()))
                }
            }
            Some(m) => Err(format!(
                "{} is a {}, not a folder",
                dir.display(),
                file_kind(&m.file_type())
            )),
            None => Err(format!("{} cannot be resolved", dir.display())),
        };
    }
}

/// Whether `dir` accepts new files (a probe file is created and removed: permission
/// bits do not tell for root or on read-only mounts).
fn writable(dir: &Path) -> bool {
    let probe = dir.join(format!(".flexcrank-probe-{}", std::process::id()));
    let ok = std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(&probe)
        .is_ok();
    let _ = std::fs::remove_file(&probe);
    ok
}

/// Before any work: `path` (a result file, option `--out`) passes the rules of the
/// module documentation (symlinks followed; a regular file or nothing; not a mount
/// point; its nearest existing folder accepts files). Stale temporary files of `path`
/// from killed runs are removed.
pub(crate) fn check_output_file(path: &Path) -> std::io::Result<()> {
    check_output_file_as("--out", path)
}

/// [`check_output_file`] with the option named `option` in the error.
pub(crate) fn check_output_file_as(option: &str, path: &Path) -> std::io::Result<()> {
    let refuse = |rule: String| io_err(format!("{option} {}: {rule}", path.display()));
    let (end, meta) = checked_output(path).map_err(refuse)?;
    match meta {
        Some(m) if m.is_dir() => return Err(refuse("is a folder, not a file".into())),
        Some(m) if !m.is_file() => {
            return Err(refuse(format!(
                "is a {}; only a regular file is replaced",
                file_kind(&m.file_type())
            )))
        }
        Some(_) if is_mount_point(&end) => {
            return Err(refuse(
                "is a mount point (the result replaces the file by a rename, which cannot replace a mount point)".into(),
            ))
        }
        _ => {}
    }
    if end.file_name().is_none() {
        return Err(refuse("has no file name".into()));
    }
    let parent = end
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if parent.is_dir() {
        let name = end
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        sweep_temp_files(parent, Some(&name), false);
    }
    Ok(())
}

/// The checks that files and folders share: the nearest existing folder above `path`
/// accepts files, `path`'s symlinks resolve (and the folder above where they end, when
/// they do, accepts files too). Returns where they end and what is there.
fn checked_output(path: &Path) -> Result<(PathBuf, Option<std::fs::Metadata>), String> {
    if path.as_os_str().is_empty() {
        return Err("is empty".into());
    }
    writable_ancestor(path)?;
    let (end, meta) = follow_links(path)?;
    if end != path {
        writable_ancestor(&end)
            .map_err(|rule| format!("(a symlink to {}): {rule}", end.display()))?;
    }
    Ok((end, meta))
}

/// Before any work: `dir` (a result folder, option `--out-dir`) passes the rules of the
/// module documentation (symlinks followed; a folder or nothing; not a mount point; its
/// nearest existing folder accepts files).
pub(crate) fn check_output_dir(dir: &Path) -> std::io::Result<()> {
    check_output_dir_as("--out-dir", dir)
}

/// [`check_output_dir`] with the option named `option` in the error.
pub(crate) fn check_output_dir_as(option: &str, dir: &Path) -> std::io::Result<()> {
    let refuse = |rule: String| io_err(format!("{option} {}: {rule}", dir.display()));
    split_target(dir).map_err(|_| refuse("cannot be a result folder".into()))?;
    let (end, meta) = checked_output(dir).map_err(refuse)?;
    match meta {
        Some(m) if m.is_file() => Err(refuse("is a file, not a folder".into())),
        Some(m) if !m.is_dir() => Err(refuse(format!(
            "is a {}, not a folder",
            file_kind(&m.file_type())
        ))),
        Some(_) if is_mount_point(&end) => Err(refuse(
            "is a mount point (results are swapped in by renaming the folder, which cannot replace a mount point; give a folder inside it)".into(),
        )),
        Some(_) => split_target(&end)
            .map(|_| ())
            .map_err(|_| refuse("cannot be a result folder".into())),
        None => Ok(()),
    }
}

/// Whether a process with this id runs (Linux: /proc; elsewhere assumed running, so
/// nothing of another process is removed).
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// The pid in a temporary name `<stem>.<pid>-<n>.tmp`, if it is one.
fn temp_pid(name: &str) -> Option<(&str, u32)> {
    let rest = name.strip_suffix(".tmp")?;
    let (stem, tail) = rest.rsplit_once('.')?;
    let (pid, n) = tail.split_once('-')?;
    n.parse::<u64>().ok()?;
    Some((stem, pid.parse().ok()?))
}

/// Remove temporary files `<stem>.<pid>-<n>.tmp` of dead processes in `dir` (only those
/// of `stem` when given; recursively when `deep`). Returns how many were removed.
pub(crate) fn sweep_temp_files(dir: &Path, stem: Option<&str>, deep: bool) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        let Ok(ft) = e.file_type() else { continue };
        if ft.is_dir() && deep {
            n += sweep_temp_files(&path, stem, true);
        } else if ft.is_file() {
            if let Some((s, pid)) = temp_pid(&name) {
                if stem.is_none_or(|want| want == s)
                    && !alive(pid)
                    && std::fs::remove_file(&path).is_ok()
                {
                    n += 1;
                }
            }
        }
    }
    n
}

/// The pid of a staging (`.<name>.staging-<pid>`) or old (`.<name>.old-<pid>`) folder.
fn side_pid(entry: &str, name: &str, kind: &str) -> Option<u32> {
    entry
        .strip_prefix(&format!(".{name}.{kind}-"))?
        .parse()
        .ok()
}

/// Finish or undo what an interrupted run left beside and inside `target`: a complete
/// staging folder (with its manifest) replaces a missing target, else the old folder is
/// put back; every other staging and old folder of a dead process and every stale
/// temporary file is removed. Returns how many paths were removed or restored.
pub fn recover(target: &Path) -> std::io::Result<usize> {
    let (parent, name) = split_target(target)?;
    let target = parent.join(&name);
    let Ok(entries) = std::fs::read_dir(&parent) else {
        return Ok(0);
    };
    let (mut staging, mut old) = (Vec::new(), Vec::new());
    for e in entries.flatten() {
        let entry = e.file_name().to_string_lossy().to_string();
        if side_pid(&entry, &name, "staging").is_some_and(|p| !alive(p)) {
            staging.push(e.path());
        } else if side_pid(&entry, &name, "old").is_some_and(|p| !alive(p)) {
            old.push(e.path());
        }
    }
    let mut n = 0;
    if !target.exists() {
        let done = staging.iter().position(|s| s.join(MANIFEST).is_file());
        let from = match done {
            Some(i) => Some(staging.remove(i)),
            None if !old.is_empty() => Some(old.remove(0)),
            None => None,
        };
        if let Some(from) = from {
            std::fs::rename(&from, &target)?;
            n += 1;
        }
    }
    for p in staging.iter().chain(&old) {
        remove_path(p);
        n += 1;
    }
    if target.is_dir() {
        n += sweep_temp_files(&target, None, true);
    }
    Ok(n)
}

/// Relative paths of every file under `root` (sorted).
fn files_under(root: &Path) -> std::io::Result<BTreeSet<PathBuf>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeSet<PathBuf>) -> std::io::Result<()> {
        for e in std::fs::read_dir(dir)? {
            let e = e?;
            let path = e.path();
            if e.file_type()?.is_dir() {
                walk(root, &path, out)?;
            } else if let Ok(rel) = path.strip_prefix(root) {
                out.insert(rel.to_path_buf());
            }
        }
        Ok(())
    }
    let mut out = BTreeSet::new();
    if root.is_dir() {
        walk(root, root, &mut out)?;
    }
    Ok(out)
}

/// The files a previous run listed in `dir`'s manifest.
fn manifest_of(dir: &Path) -> BTreeSet<PathBuf> {
    read_input_to_string(MANIFEST, &dir.join(MANIFEST), MAX_RESULT_BYTES)
        .unwrap_or_default()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .map(PathBuf::from)
        .collect()
}

/// A result folder being written: everything goes into [`Staging::path`], then
/// [`Staging::commit`] swaps it in whole. Dropped without commit, it removes itself.
#[derive(Debug)]
pub(crate) struct Staging {
    target: PathBuf,
    dir: PathBuf,
    old: PathBuf,
    committed: bool,
    /// Files of this kind of run that this run does not write ([`Staging::owns`]).
    owned: Vec<PathBuf>,
}

impl Staging {
    /// Recover what an earlier run left (see [`recover`]), then create an empty staging
    /// folder beside `target` (creating `target`'s parent folders). A symlink `target`
    /// is followed: the folder it points to is replaced (the link stays).
    pub(crate) fn begin(target: &Path) -> std::io::Result<Self> {
        check_output_dir(target)?;
        let resolved = resolve_output(target)?;
        let target = resolved.as_path();
        recover(target)?;
        let (parent, name) = split_target(target)?;
        std::fs::create_dir_all(&parent)?;
        let pid = std::process::id();
        let dir = parent.join(format!(".{name}.staging-{pid}"));
        let old = parent.join(format!(".{name}.old-{pid}"));
        remove_path(&dir);
        register(&dir);
        std::fs::create_dir(&dir)?;
        Ok(Self {
            target: parent.join(name),
            dir,
            old,
            committed: false,
            owned: Vec::new(),
        })
    }

    /// A file this kind of run writes only at times (a merged comparison has no
    /// `timing.json`): the target's copy is not carried over even where no manifest
    /// lists it, so that the folder holds no file of another run.
    pub(crate) fn owns(&mut self, rel: impl Into<PathBuf>) {
        self.owned.push(rel.into());
    }

    /// Where the run writes its files.
    pub(crate) fn path(&self) -> &Path {
        &self.dir
    }

    /// Write the manifest, carry over foreign files of the target, and swap the staging
    /// folder in place of the target. Returns the manifest's file list.
    pub(crate) fn commit(mut self) -> std::io::Result<Vec<PathBuf>> {
        let files = files_under(&self.dir)?;
        let mut text = String::from("# flexcrank run manifest: every file this run wrote\n");
        for f in &files {
            text.push_str(&f.to_string_lossy());
            text.push('\n');
        }
        self.carry_over(&files)?;
        // the manifest last: a staging folder with a manifest is complete
        write_replacing(&self.dir.join(MANIFEST), text.as_bytes())?;
        {
            let mut guard = live();
            guard.push(self.old.clone());
            if self.target.exists() {
                std::fs::rename(&self.target, &self.old)?;
            }
            std::fs::rename(&self.dir, &self.target)?;
            self.committed = true;
        }
        unregister(&self.dir);
        remove_path(&self.old);
        unregister(&self.old);
        Ok(files.into_iter().collect())
    }

    /// Hard-link (or copy) into the staging folder every file of the target that the
    /// target's manifest does not list and this run did not write.
    fn carry_over(&self, written: &BTreeSet<PathBuf>) -> std::io::Result<()> {
        let previous = manifest_of(&self.target);
        for rel in files_under(&self.target)? {
            if rel == Path::new(MANIFEST)
                || previous.contains(&rel)
                || written.contains(&rel)
                || self.owned.contains(&rel)
            {
                continue;
            }
            if temp_pid(&rel.file_name().unwrap_or_default().to_string_lossy()).is_some() {
                continue;
            }
            let (from, to) = (self.target.join(&rel), self.dir.join(&rel));
            if let Some(d) = to.parent() {
                std::fs::create_dir_all(d)?;
            }
            if let Err(e) = std::fs::hard_link(&from, &to) {
                // a copy opens the file: only a regular one (a FIFO would block)
                if !std::fs::symlink_metadata(&from).is_ok_and(|m| m.is_file()) {
                    return Err(io_err(format!("cannot carry over {}: {e}", from.display())));
                }
                std::fs::copy(&from, &to)?;
            }
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            remove_path(&self.dir);
            unregister(&self.dir);
        }
    }
}

/// Deserialisers for numbers that JSON cannot hold: `serde_json` writes a NaN or an
/// infinity as `null`, and these read such a `null` back as NaN (a value the study
/// could not compute), so that a result file written with one reads back.
pub(crate) mod nan {
    use serde::{Deserialize, Deserializer};

    fn or_nan(v: Option<f64>) -> f64 {
        v.unwrap_or(f64::NAN)
    }

    /// One number.
    pub(crate) fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(or_nan(Option::deserialize(d)?))
    }

    /// A list of numbers.
    pub(crate) fn vec<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?
            .into_iter()
            .map(or_nan)
            .collect())
    }

    /// A fixed number of numbers.
    pub(crate) fn array<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f64; N], D::Error>
    where
        [Option<f64>; N]: Deserialize<'de>,
    {
        Ok(<[Option<f64>; N]>::deserialize(d)?.map(or_nan))
    }

    /// Rows of a fixed number of numbers.
    pub(crate) fn rows<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<Vec<[f64; N]>, D::Error>
    where
        [Option<f64>; N]: Deserialize<'de>,
    {
        Ok(Vec::<[Option<f64>; N]>::deserialize(d)?
            .into_iter()
            .map(|r| r.map(or_nan))
            .collect())
    }
}
