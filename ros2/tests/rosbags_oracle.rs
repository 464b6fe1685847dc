//! The golden files and the type hashes against PyPI `rosbags` (its Jazzy type store): runs
//! `tests/golden.py check`; the attachment and GID files against eclipse-zenoh and xxhash
//! (`tests/rmw_oracle.py check`, skipped with a message where they are absent). `golden.py` runs with rosbags installed by pip into a scratch folder when missing;
//! skipped with a notice where pip cannot install it (no network).

use std::path::Path;
use std::process::Command;

fn can_import(pythonpath: Option<&str>) -> bool {
    let mut c = Command::new("python3");
    c.args(["-c", "import rosbags.typesys, numpy"]);
    if let Some(p) = pythonpath {
        c.env("PYTHONPATH", p);
    }
    c.output().is_ok_and(|o| o.status.success())
}

#[test]
fn golden_bytes_and_hashes_equal_rosbags() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut pythonpath = None;
    if !can_import(None) {
        let target = std::env::temp_dir().join(format!("teleop-rosbags-{}", std::process::id()));
        let t = target.display().to_string();
        let pip = Command::new("python3")
            .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--target", &t, "rosbags"])
            .output();
        match pip {
            Ok(o) if o.status.success() && can_import(Some(&t)) => pythonpath = Some(t),
            Ok(o) => {
                eprintln!("skipped: pip could not install rosbags: {}", String::from_utf8_lossy(&o.stderr).trim());
                return;
            }
            Err(e) => {
                eprintln!("skipped: python3 not runnable: {e}");
                return;
            }
        }
    }
    let mut c = Command::new("python3");
    c.arg(dir.join("tests/golden.py")).arg("check");
    if let Some(p) = &pythonpath {
        c.env("PYTHONPATH", p);
    }
    let out = c.output().expect("python3 runs");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("{text}");
    assert!(out.status.success(), "the Rust side differs from rosbags:\n{text}");
    assert!(text.contains("agree with rosbags"), "the check ran: {text}");
}

#[test]
fn attachment_and_gid_files_equal_zenoh_ext_and_xxhash() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = match Command::new("python3").arg(dir.join("tests/rmw_oracle.py")).arg("check").output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("skipped: python3 not runnable: {e}");
            return;
        }
    };
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("{text}");
    assert!(out.status.success(), "the golden files differ from the oracles:\n{text}");
    assert!(text.contains("agree with zenoh.ext") || text.starts_with("skipped:"), "{text}");
}
