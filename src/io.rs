//! Output helpers: atomic file writes and the trajectory CSV of `flexcrank simulate`.

use crate::mechanism::Trajectory;
use crate::rig::Rig;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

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
