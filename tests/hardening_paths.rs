//! Paths the program reads or writes that are not plain files: FIFOs, devices, sockets,
//! dangling symlinks, symlink loops, mount points (the hostile tester's reproducers).
//! Bad input: exit 2, one line naming the field or option, the path and the rule, before
//! any work, and nothing written. Every run goes through a child process with a deadline
//! and a 4 GiB address-space limit, so a regression fails the test instead of hanging it
//! or exhausting the machine's memory.
#![cfg(unix)]

use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

const RIG: &str = "experiments/rigs/paper-rig.toml";
const EXP: &str = "experiments/paper/enlarged-10x50.toml";
/// Longest a bad-input run may take (they are refused before any work; a blocked open
/// or a run that does the work first shows up as a timeout or a wrong exit code).
const DEADLINE: Duration = Duration::from_secs(60);

/// Run the binary from the repository root with no standard input, under `ulimit -v`
/// (4 GiB, the crate's memory limit) and [`DEADLINE`]: (exit code, standard error).
fn run(args: &[&str]) -> (i32, String) {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 4194304 2>/dev/null; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_flexcrank"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?}: still running after {DEADLINE:?} (blocked?)");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status.code().unwrap_or(-1), reader.join().unwrap())
}

/// Exit 2 and one line on standard error containing every `expect`.
fn assert_rejected(args: &[&str], expect: &[&str]) {
    let (code, err) = run(args);
    assert_eq!(code, 2, "{args:?}: exit {code}, stderr {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    for e in expect {
        assert!(err.contains(e), "{args:?}: {err:?} lacks {e:?}");
    }
}

/// Every entry under `dir` (not following symlinks), with its kind, sorted.
fn listing(dir: &Path) -> Vec<(PathBuf, String)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(PathBuf, String)>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let ft = e.file_type().unwrap();
            let rel = e.path().strip_prefix(root).unwrap().to_path_buf();
            out.push((rel, format!("{ft:?}")));
            if ft.is_dir() {
                walk(root, &e.path(), out);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn mkfifo(p: &Path) {
    let ok = Command::new("mkfifo").arg(p).status().unwrap().success();
    assert!(ok, "mkfifo {}", p.display());
}

/// The identification experiment of `experiments/identify/peer-omega300.toml` with its
/// CSV target at `target` (absolute rig path), written into `dir`.
fn identify_experiment(dir: &Path, target: &Path) -> PathBuf {
    let text = format!(
        r#"name = "paths-test"
rig = "{rig}"
rig_set = ["rod.stiffening=\"nonlinear\"", "rod.lateral_modes=4"]
seed = 1
{designs}
[target]
kind = "csv"
path = "{target}"
time_column = "t"
column = "w_mid"
"#,
        rig = common::rig_path("paper-rig.toml").display(),
        designs = common::LENGTHS_DESIGN,
        target = target.display(),
    );
    let path = dir.join("exp.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// `synth` of an identification experiment whose target is `target`: refused with
/// `expect`, nothing written.
fn target_rejected(dir: &Path, target: &Path, expect: &[&str]) {
    let exp = identify_experiment(dir, target);
    let out = dir.join("res");
    let before = listing(dir);
    assert_rejected(&["synth", s(&exp), "--out-dir", s(&out)], expect);
    assert_eq!(listing(dir), before, "something was written");
}

// ---- inputs -------------------------------------------------------------------------

#[test]
fn fifo_target_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("target.csv");
    mkfifo(&fifo);
    target_rejected(
        dir.path(),
        &fifo,
        &["target.path", s(&fifo), "must be a regular file", "FIFO"],
    );
    // a symlink to the FIFO is the FIFO
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&fifo, &link).unwrap();
    target_rejected(
        dir.path(),
        &link,
        &["target.path", s(&link), "must be a regular file", "FIFO"],
    );
}

#[test]
fn dev_zero_target_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    target_rejected(
        dir.path(),
        Path::new("/dev/zero"),
        &[
            "target.path",
            "/dev/zero",
            "must be a regular file",
            "character device",
        ],
    );
}

#[test]
fn oversized_target_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.csv");
    // sparse: no disk space used
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(300 << 20).unwrap();
    drop(f);
    target_rejected(
        dir.path(),
        &big,
        &["target.path", s(&big), "the limit is 256 MiB"],
    );
}

#[test]
fn target_through_a_symlink_still_reads() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("peer.csv");
    std::os::unix::fs::symlink(root().join("golden/peer/w_mid_omega300.csv"), &link).unwrap();
    let exp = identify_experiment(dir.path(), &link);
    flexcrank::experiment::LoadedExperiment::load(&exp, &[]).expect("a symlinked CSV target loads");
    // a dangling one is refused with the field
    let dangling = dir.path().join("gone.csv");
    std::os::unix::fs::symlink(dir.path().join("nowhere.csv"), &dangling).unwrap();
    target_rejected(
        dir.path(),
        &dangling,
        &["target.path", s(&dangling), "cannot be read"],
    );
}

// ---- result folders (--out-dir) -----------------------------------------------------

/// `synth EXP --out-dir out` (2 generations: a run that is not refused is short).
fn synth_args(out: &Path) -> Vec<String> {
    [
        "synth",
        EXP,
        "--set",
        "ga.generations=2",
        "--out-dir",
        s(out),
    ]
    .iter()
    .map(|a| a.to_string())
    .collect()
}

fn out_dir_rejected(dir: &Path, out: &Path, expect: &[&str]) {
    let before = listing(dir);
    let args = synth_args(out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    assert_rejected(&args, expect);
    assert_eq!(listing(dir), before, "something was written or moved");
}

#[test]
fn dangling_symlink_out_dir_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("res");
    std::os::unix::fs::symlink(dir.path().join("nowhere"), &link).unwrap();
    out_dir_rejected(
        dir.path(),
        &link,
        &["--out-dir", s(&link), "dangling symlink"],
    );
    // a missing folder below a dangling symlink cannot be created
    let below = link.join("sub");
    out_dir_rejected(
        dir.path(),
        &below,
        &["--out-dir", s(&below), "dangling symlink"],
    );
}

#[test]
fn symlink_loop_out_dir_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    std::os::unix::fs::symlink(&b, &a).unwrap();
    std::os::unix::fs::symlink(&a, &b).unwrap();
    out_dir_rejected(dir.path(), &a, &["--out-dir", s(&a), "symlink loop"]);
    let below = a.join("sub");
    out_dir_rejected(dir.path(), &below, &["--out-dir", s(&below), "symlink"]);
}

/// A tmpfs mounted on a temporary folder, unmounted on drop.
struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn mount_point_out_dir_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "flexcrank-test"])
        .arg(&mnt)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: `mount -t tmpfs` is not permitted here (not root or no CAP_SYS_ADMIN); the check itself is io::check_output_dir");
        return;
    }
    let _guard = Mount(mnt.clone());
    out_dir_rejected(dir.path(), &mnt, &["--out-dir", s(&mnt), "mount point"]);
    // through a symlink too
    let link = dir.path().join("link");
    std::os::unix::fs::symlink(&mnt, &link).unwrap();
    out_dir_rejected(dir.path(), &link, &["--out-dir", s(&link), "mount point"]);
}

#[test]
fn non_folder_out_dirs_name_what_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    mkfifo(&fifo);
    out_dir_rejected(dir.path(), &fifo, &["--out-dir", s(&fifo), "FIFO"]);
    let file = dir.path().join("file");
    std::fs::write(&file, "keep").unwrap();
    out_dir_rejected(
        dir.path(),
        &file,
        &["--out-dir", s(&file), "is a file, not a folder"],
    );
}

#[test]
fn symlinked_out_dir_is_written_through_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real");
    std::fs::create_dir(&real).unwrap();
    std::fs::write(real.join("mine.txt"), "user").unwrap();
    let link = dir.path().join("res");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let args = synth_args(&link);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink(),
        "the link was replaced"
    );
    assert!(
        real.join("manifest.txt").is_file(),
        "{:?}",
        listing(dir.path())
    );
    assert_eq!(
        std::fs::read_to_string(real.join("mine.txt")).unwrap(),
        "user"
    );
    let names: Vec<_> = listing(dir.path())
        .into_iter()
        .filter(|(p, _)| p.components().count() == 1)
        .map(|(p, _)| p)
        .collect();
    assert_eq!(names, [PathBuf::from("real"), PathBuf::from("res")]);
}

// ---- result files (--out) -----------------------------------------------------------

fn out_rejected(dir: &Path, out: &Path, expect: &[&str]) {
    let before = listing(dir);
    assert_rejected(&["simulate", RIG, "--out", s(out)], expect);
    assert_eq!(listing(dir), before, "something was written or replaced");
}

fn is_char_device(p: &Path) -> bool {
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_char_device())
}

#[test]
fn out_onto_a_device_node_keeps_the_node() {
    // first a private node (char 1,3 is the null device), so that a regression replaces
    // that one and the assertion stops before the system's /dev/null is touched
    let dir = tempfile::tempdir().unwrap();
    let node = dir.path().join("null");
    let made = Command::new("mknod")
        .arg(&node)
        .args(["c", "1", "3"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if made {
        out_rejected(
            dir.path(),
            &node,
            &["--out", s(&node), "character device", "regular file"],
        );
        assert!(is_char_device(&node), "the node was replaced");
    } else {
        eprintln!("note: mknod is not permitted here; only /dev/null is checked");
    }
    assert!(is_char_device(Path::new("/dev/null")));
    assert_rejected(
        &["simulate", RIG, "--out", "/dev/null"],
        &["--out", "/dev/null", "character device"],
    );
    assert!(
        is_char_device(Path::new("/dev/null")),
        "/dev/null was replaced"
    );
}

#[test]
fn fifo_and_socket_as_out_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo.csv");
    mkfifo(&fifo);
    out_rejected(dir.path(), &fifo, &["--out", s(&fifo), "FIFO"]);
    let sock = dir.path().join("sock.csv");
    let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    out_rejected(dir.path(), &sock, &["--out", s(&sock), "socket"]);
}

#[test]
fn directory_as_out_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    out_rejected(dir.path(), &sub, &["--out", s(&sub), "is a folder"]);
    let link = dir.path().join("link");
    std::os::unix::fs::symlink(&sub, &link).unwrap();
    out_rejected(dir.path(), &link, &["--out", s(&link), "is a folder"]);
}

#[test]
fn dangling_and_looping_symlinks_as_out_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("out.csv");
    std::os::unix::fs::symlink(dir.path().join("nowhere.csv"), &link).unwrap();
    out_rejected(dir.path(), &link, &["--out", s(&link), "dangling symlink"]);
    let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    std::os::unix::fs::symlink(&b, &a).unwrap();
    std::os::unix::fs::symlink(&a, &b).unwrap();
    out_rejected(dir.path(), &a, &["--out", s(&a), "symlink loop"]);
}

#[test]
fn symlinked_out_is_written_through_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.csv");
    std::fs::write(&real, "old").unwrap();
    let link = dir.path().join("out.csv");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let (code, err) = run(&["simulate", RIG, "--out", s(&link)]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read_to_string(&real).unwrap().starts_with("t,"));
    assert_eq!(listing(dir.path()).len(), 2, "{:?}", listing(dir.path()));
}

// ---- the checked reader itself (flexcrank::io) --------------------------------------

/// `f` on another thread, which must finish within 20 s (a blocked open fails the test).
fn within_deadline<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(20))
        .expect("still running after 20 s (blocked?)")
}

#[test]
fn checked_reader_refuses_what_is_not_a_bounded_regular_file() {
    use flexcrank::io::{read_input, read_input_to_string, InputFileError};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_path_buf();
    let refused = |path: &Path, limit: u64, expect: &[&str]| {
        let p = path.to_path_buf();
        let e: InputFileError =
            within_deadline(move || read_input("field.x", &p, limit)).expect_err("refused");
        let line = e.to_string();
        assert!(
            line.starts_with(&format!("field.x = {}: ", path.display())),
            "{line}"
        );
        assert_eq!(line.lines().count(), 1, "{line}");
        for x in expect {
            assert!(line.contains(x), "{line:?} lacks {x:?}");
        }
    };
    let fifo = d.join("fifo");
    mkfifo(&fifo);
    refused(&fifo, 1 << 20, &["must be a regular file, it is a FIFO"]);
    refused(Path::new("/dev/zero"), 1 << 20, &["character device"]);
    refused(&d, 1 << 20, &["must be a regular file, it is a folder"]);
    let sock = d.join("sock");
    let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    refused(&sock, 1 << 20, &["socket"]);
    let dangling = d.join("dangling");
    std::os::unix::fs::symlink(d.join("nowhere"), &dangling).unwrap();
    refused(&dangling, 1 << 20, &["cannot be read", "dangling symlink"]);
    let (a, b) = (d.join("a"), d.join("b"));
    std::os::unix::fs::symlink(&b, &a).unwrap();
    std::os::unix::fs::symlink(&a, &b).unwrap();
    refused(&a, 1 << 20, &["cannot be read", "symlink loop"]);
    refused(&d.join("missing"), 1 << 20, &["cannot be read"]);
    let file = d.join("eleven");
    std::fs::write(&file, "01234567890").unwrap();
    refused(&file, 10, &["is 11 bytes; the limit is 10 bytes"]);
    assert_eq!(read_input("f", &file, 11).unwrap(), b"01234567890");
    let link = d.join("link");
    std::os::unix::fs::symlink(&file, &link).unwrap();
    assert_eq!(read_input_to_string("f", &link, 11).unwrap(), "01234567890");
    // a regular file that says it is empty and is not (/proc): the read stops at the limit
    if Path::new("/proc/self/status").is_file() {
        refused(
            Path::new("/proc/self/status"),
            10,
            &["grew beyond the limit of 10 bytes"],
        );
    }
    let latin1 = d.join("latin1");
    std::fs::write(&latin1, b"ok\xe9").unwrap();
    let e = read_input_to_string("f", &latin1, 100).unwrap_err();
    assert!(e.to_string().contains("is not UTF-8 text"), "{e}");
}

/// The rig and experiment files go through the same reader as a CSV target
/// (`flexcrank::io::read_input_to_string`): a FIFO or a device is refused, never read.
#[test]
fn rig_and_experiment_files_must_be_regular_files() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("rig.toml");
    mkfifo(&fifo);
    let out = dir.path().join("out.csv");
    assert_rejected(
        &["simulate", s(&fifo), "--out", s(&out)],
        &[s(&fifo), "must be a regular file", "FIFO"],
    );
    assert_rejected(
        &["synth", s(&fifo), "--out-dir", s(&dir.path().join("res"))],
        &[s(&fifo), "must be a regular file", "FIFO"],
    );
    assert_rejected(
        &["simulate", "/dev/zero", "--out", s(&out)],
        &["/dev/zero", "must be a regular file", "character device"],
    );
    let big = dir.path().join("big.toml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(2 << 20)
        .unwrap();
    assert_rejected(
        &["simulate", s(&big), "--out", s(&out)],
        &[s(&big), "the limit is 1 MiB"],
    );
}

/// Every input file is checked to be a regular file before it is read: the experiment of
/// `compare --check`, an experiment's `rig`, and `simulate`'s rig file named by a
/// symlink to a FIFO (none of them blocks).
#[test]
fn every_input_file_must_be_a_regular_file() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo1");
    mkfifo(&fifo);
    assert_rejected(
        &["compare", s(&fifo), "--check"],
        &["experiment", s(&fifo), "must be a regular file", "FIFO"],
    );
    let text = std::fs::read_to_string(root().join(EXP)).unwrap();
    let rig_line = text.lines().find(|l| l.starts_with("rig =")).unwrap();
    let exp = dir.path().join("fifo-rig.toml");
    std::fs::write(
        &exp,
        text.replace(rig_line, &format!("rig = \"{}\"", fifo.display())),
    )
    .unwrap();
    let before = listing(dir.path());
    assert_rejected(
        &["synth", s(&exp), "--out-dir", s(&dir.path().join("res"))],
        &["rig", s(&fifo), "must be a regular file", "FIFO"],
    );
    assert_rejected(
        &["compare", s(&exp), "--check"],
        &["rig", s(&fifo), "must be a regular file", "FIFO"],
    );
    let link = dir.path().join("rig-link.toml");
    std::os::unix::fs::symlink(&fifo, &link).unwrap();
    assert_rejected(
        &["simulate", s(&link)],
        &["rig", s(&link), "must be a regular file", "FIFO"],
    );
    assert_eq!(
        listing(dir.path()).len(),
        before.len() + 1,
        "something was written"
    );
}

// ---- outputs onto inputs ------------------------------------------------------------

/// `simulate RIG --out RIG` (the same path, a symlink to it or a hard link) would
/// replace the rig file with the trajectory: refused before the simulation, the rig
/// file unchanged.
#[test]
fn simulate_out_onto_its_rig_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("paper-rig.toml");
    std::fs::copy(root().join(RIG), &rig).unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&rig, &link).unwrap();
    let hard = dir.path().join("hard.csv");
    std::fs::hard_link(&rig, &hard).unwrap();
    let before = std::fs::read(&rig).unwrap();
    for out in [&rig, &link, &hard] {
        assert_rejected(
            &["simulate", s(&rig), "--out", s(out)],
            &["--out", s(out), "rig", s(&rig), "would replace"],
        );
    }
    assert_eq!(std::fs::read(&rig).unwrap(), before, "the rig file changed");
}

/// `synth` and `compare` with an output folder that holds the experiment's CSV target
/// (or the experiment itself, or its rig): the folder is replaced as a whole, so they
/// are refused before the work, naming the field and the file; nothing changes.
#[test]
fn result_folder_holding_an_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let x2 = dir.path().join("x2");
    std::fs::create_dir(&x2).unwrap();
    let target = x2.join("response.csv");
    std::fs::copy(root().join("golden/peer/w_mid_omega300.csv"), &target).unwrap();
    let measured = std::fs::read(&target).unwrap();
    let exp = identify_experiment(&x2, &target);
    let before = listing(dir.path());
    assert_rejected(
        &["synth", s(&exp), "--out-dir", s(&x2)],
        &["--out-dir", s(&x2), "holds", "would replace"],
    );
    assert_rejected(
        &["compare", s(&exp), "--check", "--out-dir", s(&x2)],
        &["--out-dir", s(&x2), "holds", "would replace"],
    );
    // the target alone inside the folder (the experiment elsewhere)
    let exp2 = identify_experiment(dir.path(), &target);
    assert_rejected(
        &["synth", s(&exp2), "--out-dir", s(&x2)],
        &["--out-dir", s(&x2), "target.path", s(&target)],
    );
    assert_eq!(listing(dir.path()).len(), before.len() + 1);
    assert_eq!(
        std::fs::read(&target).unwrap(),
        measured,
        "the target changed"
    );
    // the rig inside the output folder
    let rigs = dir.path().join("rigs");
    std::fs::create_dir(&rigs).unwrap();
    std::fs::copy(root().join(RIG), rigs.join("paper-rig.toml")).unwrap();
    let text = std::fs::read_to_string(root().join(EXP)).unwrap();
    let rig_line = text.lines().find(|l| l.starts_with("rig =")).unwrap();
    let e3 = dir.path().join("e3.toml");
    std::fs::write(&e3, text.replace(rig_line, "rig = \"rigs/paper-rig.toml\"")).unwrap();
    assert_rejected(
        &["synth", s(&e3), "--out-dir", s(&rigs)],
        &["--out-dir", "rig", "paper-rig.toml"],
    );
}

/// `reproduce` into a folder that holds its study files or its scenario files.
#[test]
fn reproduce_into_its_inputs_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let studies = dir.path().join("res").join("studies");
    std::fs::create_dir_all(&studies).unwrap();
    for e in std::fs::read_dir(root().join("experiments/studies")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), studies.join(e.file_name())).unwrap();
    }
    let res = dir.path().join("res");
    assert_rejected(
        &["reproduce", "--studies", s(&studies), "--out-dir", s(&res)],
        &["--out-dir", s(&res), "--studies", "would replace"],
    );
    let exps = dir.path().join("exps").join("paper");
    std::fs::create_dir_all(&exps).unwrap();
    let out = dir.path().join("exps");
    assert_rejected(
        &["reproduce", "--experiments", s(&exps), "--out-dir", s(&out)],
        &["--out-dir", s(&out), "--experiments", "would replace"],
    );
    assert!(exps.is_dir());
}

/// A folder named like a study or scenario file is refused by name, not skipped: the
/// study folder and the scenario folder list their `*.toml` entries the same way.
#[test]
fn a_folder_named_like_a_study_or_scenario_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let studies = dir.path().join("studies");
    std::fs::create_dir_all(studies.join("x.toml")).unwrap();
    let out = dir.path().join("out");
    assert_rejected(
        &["reproduce", "--studies", s(&studies), "--out-dir", s(&out)],
        &[
            s(&studies.join("x.toml")),
            "must be a regular file, it is a folder",
        ],
    );
    let exps = dir.path().join("exps");
    std::fs::create_dir_all(exps.join("y.toml")).unwrap();
    assert_rejected(
        &["reproduce", "--experiments", s(&exps), "--out-dir", s(&out)],
        &[
            s(&exps.join("y.toml")),
            "must be a regular file, it is a folder",
        ],
    );
    assert!(!out.exists(), "nothing written");
}
