//! The golden files and the type hashes against PyPI `rosbags` (its Jazzy type store): runs
//! `tests/golden.py check`; the attachment and GID files against eclipse-zenoh and xxhash
//! (`tests/rmw_oracle.py check`). Each skips, naming the python3 modules it needs, where they are
//! absent (`pip install numpy rosbags eclipse-zenoh==1.10.2 xxhash`).

use std::path::Path;
use std::process::Command;

#[test]
fn golden_bytes_and_hashes_equal_rosbags() {
    test_needs::need!(test_needs::python(&["numpy", "rosbags.typesys"]));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new("python3").arg(dir.join("tests/golden.py")).arg("check").output().expect("python3 runs");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("{text}");
    assert!(out.status.success(), "the Rust side differs from rosbags:\n{text}");
    assert!(text.contains("agree with rosbags"), "the check ran: {text}");
}

#[test]
fn attachment_and_gid_files_equal_zenoh_ext_and_xxhash() {
    test_needs::need!(test_needs::python(&["xxhash", "zenoh.ext"]));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new("python3").arg(dir.join("tests/rmw_oracle.py")).arg("check").output().expect("python3 runs");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("{text}");
    assert!(out.status.success(), "the golden files differ from the oracles:\n{text}");
    assert!(text.contains("agree with zenoh.ext"), "the check ran: {text}");
}
