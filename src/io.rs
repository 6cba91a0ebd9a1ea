//! Output helpers: atomic file writes, atomic result folders and the trajectory CSV of
//! `flexcrank simulate`.
//!
//! - [`write_replacing`]: one file, through a temporary name and a rename.
//! - [`Staging`]: a whole run written into a staging folder beside the target
//!   (`.<name>.staging-<pid>`), with a manifest (`manifest.txt`) listing every file of
//!   the run, then swapped in by two renames (target -> `.<name>.old-<pid>`, staging ->
//!   target) under the same lock the interrupt handler takes. An interrupted run leaves
//!   the previous complete results or the new complete ones; [`recover`] (run at the
//!   next start) finishes or undoes a swap that a SIGKILL cut short and sweeps stale
//!   temporary files. Files in the target that no run listed in its manifest (for
//!   example `results/rigs/*.csv` written by `simulate`) are carried over by hard link.
//! - [`install_interrupt_handler`]: on Ctrl-C (SIGINT, SIGTERM) every registered
//!   temporary path is removed before the process exits with code 130.

use crate::mechanism::Trajectory;
use crate::rig::Rig;
use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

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

/// Remove every registered temporary path now (what the interrupt handler does).
/// Returns how many there were.
pub fn remove_registered() -> usize {
    drain(&mut live())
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
/// progress ([`Staging::commit`] takes the same lock) finishes first and no new one starts.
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
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    write_replacing(path, bytes)
}

/// Write `bytes` to `path` atomically in an existing folder: a uniquely named temporary
/// file beside it (`<name>.<pid>-<n>.tmp`, created new), flushed to disk, then renamed
/// onto `path`. An interrupted run leaves the old file or the complete new one, never a
/// truncated file; on error the temporary file is removed.
pub fn write_replacing(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static SEQ: AtomicU64 = AtomicU64::new(0);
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
    let mut h: Vec<String> = ["t", "theta1", "theta2", "x", "w_mid"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    h.extend((1..=n).map(|i| format!("q{i}")));
    h.extend(["dtheta1", "dtheta2", "dx"].iter().map(|s| s.to_string()));
    h.extend((1..=n).map(|i| format!("dq{i}")));
    h.extend(
        [
            "lambda1",
            "lambda2",
            "lambda3",
            "slider_pin_fx",
            "slider_pin_fy",
            "drive_torque",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    h
}

/// The trajectory as CSV bytes (shortest round-trip decimal floats: deterministic).
pub fn trajectory_csv(rig: &Rig, traj: &Trajectory) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(trajectory_header(rig))
        .expect("in-memory write");
    for s in &traj.samples {
        let mut row: Vec<f64> = vec![s.t, s.p[0], s.p[1], s.p[2], s.w_mid];
        row.extend_from_slice(&s.p[3..]);
        row.extend_from_slice(&s.v);
        row.extend_from_slice(&s.lambda);
        row.extend_from_slice(&s.slider_pin_force());
        row.push(s.drive_torque());
        w.write_record(row.iter().map(|v| v.to_string()))
            .expect("in-memory write");
    }
    w.into_inner().expect("in-memory flush")
}

/// Name of the manifest inside a result folder: every file of the run, one per line.
pub const MANIFEST: &str = "manifest.txt";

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

/// The nearest existing ancestor of `path` (itself included).
fn existing_ancestor(path: &Path) -> PathBuf {
    let mut p = normalise(&std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf()));
    while !p.exists() {
        if !p.pop() {
            return PathBuf::from(".");
        }
    }
    p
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

/// Before any work: `path` (a result file) must not be a folder, and its folder (or the
/// nearest existing ancestor, where the missing folders will be created) must accept
/// files. Stale temporary files of `path` from killed runs are removed.
pub fn check_output_file(path: &Path) -> std::io::Result<()> {
    if path.is_dir() {
        return Err(io_err(format!(
            "--out {}: is a folder, not a file",
            path.display()
        )));
    }
    if path.file_name().is_none() {
        return Err(io_err(format!(
            "--out {}: has no file name",
            path.display()
        )));
    }
    let parent = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let anc = existing_ancestor(parent);
    if !anc.is_dir() {
        return Err(io_err(format!(
            "--out {}: {} is not a folder",
            path.display(),
            anc.display()
        )));
    }
    if !writable(&anc) {
        return Err(io_err(format!(
            "--out {}: cannot create files in {}",
            path.display(),
            anc.display()
        )));
    }
    if parent.is_dir() {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        sweep_temp_files(parent, Some(&name), false);
    }
    Ok(())
}

/// Before any work: `dir` (a result folder) must not be a file, and it or its nearest
/// existing ancestor must accept files.
pub fn check_output_dir(dir: &Path) -> std::io::Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(io_err(format!(
            "{}: is a file, not a folder",
            dir.display()
        )));
    }
    let (parent, _) = split_target(dir)?;
    let anc = existing_ancestor(&parent);
    if !anc.is_dir() {
        return Err(io_err(format!(
            "{}: {} is not a folder",
            dir.display(),
            anc.display()
        )));
    }
    if !writable(&anc) {
        return Err(io_err(format!(
            "{}: cannot create files in {}",
            dir.display(),
            anc.display()
        )));
    }
    Ok(())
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
pub fn sweep_temp_files(dir: &Path, stem: Option<&str>, deep: bool) -> usize {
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
    std::fs::read_to_string(dir.join(MANIFEST))
        .unwrap_or_default()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .map(PathBuf::from)
        .collect()
}

/// A result folder being written: everything goes into [`Staging::path`], then
/// [`Staging::commit`] swaps it in whole. Dropped without commit, it removes itself.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    dir: PathBuf,
    old: PathBuf,
    committed: bool,
}

impl Staging {
    /// Recover what an earlier run left (see [`recover`]), then create an empty staging
    /// folder beside `target` (creating `target`'s parent folders).
    pub fn begin(target: &Path) -> std::io::Result<Self> {
        check_output_dir(target)?;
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
        })
    }

    /// Where the run writes its files.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Write the manifest, carry over foreign files of the target, and swap the staging
    /// folder in place of the target. Returns the manifest's file list.
    pub fn commit(mut self) -> std::io::Result<Vec<PathBuf>> {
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
            if rel == Path::new(MANIFEST) || previous.contains(&rel) || written.contains(&rel) {
                continue;
            }
            if temp_pid(&rel.file_name().unwrap_or_default().to_string_lossy()).is_some() {
                continue;
            }
            let (from, to) = (self.target.join(&rel), self.dir.join(&rel));
            if let Some(d) = to.parent() {
                std::fs::create_dir_all(d)?;
            }
            if std::fs::hard_link(&from, &to).is_err() {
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
