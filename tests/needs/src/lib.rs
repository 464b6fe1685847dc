//! What a test needs from outside Rust, checked exactly, and the one way such a test skips.
//!
//! A test calls [`need!`] with the checks it depends on, before it does anything else:
//!
//! ```ignore
//! test_needs::need!(test_needs::python(&["numpy", "pinocchio"]));
//! ```
//!
//! When a check fails the test returns (it passes: libtest has no run-time "ignored") after
//! writing one line straight to the process's stderr, which `cargo test`'s output capture does
//! not hold back:
//!
//! `SKIPPED: <test> needs <what> (<how to install it>)`
//!
//! and, when `TELEOP_SKIPS` names a file, the same line appended to it (how `.ci/run` counts the
//! skips and re-runs exactly those tests once the tools are installed). Every install hint also
//! names `deploy/install-test-tools.sh`, the one command that installs everything any test needs.

use std::io::Write;
use std::path::Path;
use std::process::Command;

/// The one command that installs every outside tool the tests use (README, "Tests").
pub const INSTALL_ALL: &str = "deploy/install-test-tools.sh";

/// Something a test needs that is not there.
#[derive(Debug, Clone, PartialEq)]
pub struct Missing {
    /// What is missing, e.g. "python3 modules numpy, pinocchio".
    pub what: String,
    /// How to install it, e.g. "pip install numpy pin".
    pub install: String,
}

/// The PyPI package that provides an importable module (where the names differ).
pub fn pip_package(module: &str) -> &str {
    match module.split('.').next().unwrap_or(module) {
        "pinocchio" => "pin",
        "zenoh" => "eclipse-zenoh==1.10.2",
        other => other,
    }
}

/// `python3` can import every module (each tried on its own, so the missing ones are named
/// exactly, in order).
pub fn python(modules: &[&str]) -> Result<(), Missing> {
    let mut missing = Vec::new();
    for m in modules {
        match Command::new("python3").args(["-c", &format!("import {m}")]).output() {
            Ok(o) if o.status.success() => {}
            Ok(_) => missing.push(*m),
            Err(e) => {
                return Err(Missing {
                    what: format!("python3 (not runnable: {e})"),
                    install: "apt-get install python3".into(),
                })
            }
        }
    }
    if missing.is_empty() {
        return Ok(());
    }
    let mut pkgs: Vec<&str> = missing.iter().map(|m| pip_package(m)).collect();
    pkgs.dedup();
    Err(Missing {
        what: format!("python3 module{} {}", if missing.len() > 1 { "s" } else { "" }, missing.join(", ")),
        install: format!("pip install {}", pkgs.join(" ")),
    })
}

/// A program on the PATH (or at an absolute path) that runs with `args` and exits 0; `package`
/// is the Debian package that provides it.
pub fn program(name: &str, args: &[&str], package: &str) -> Result<(), Missing> {
    match Command::new(name).args(args).output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(Missing {
            what: format!("{name} (`{name} {}` exited {})", args.join(" "), o.status),
            install: format!("apt-get install {package}"),
        }),
        Err(e) => Err(Missing { what: format!("{name} ({e})"), install: format!("apt-get install {package}") }),
    }
}

/// A file that must exist (a browser at its Debian path, a shared data set).
pub fn file(path: &Path, install: &str) -> Result<(), Missing> {
    if path.exists() {
        Ok(())
    } else {
        Err(Missing { what: path.display().to_string(), install: install.into() })
    }
}

/// A network namespace can be created and deleted here (root and iproute2).
pub fn netns() -> Result<(), Missing> {
    program("ip", &["-V"], "iproute2")?;
    let ns = format!("teleop-probe-{}", std::process::id());
    let ok = Command::new("ip").args(["netns", "add", &ns]).output().is_ok_and(|o| o.status.success());
    let _ = Command::new("ip").args(["netns", "del", &ns]).output();
    if ok {
        Ok(())
    } else {
        Err(Missing {
            what: "a network namespace (`ip netns add` refused: root is needed)".into(),
            install: "run the tests as root".into(),
        })
    }
}

/// The test's name as libtest gives it (its thread's name), or the binary's.
pub fn test_name() -> String {
    std::thread::current()
        .name()
        .filter(|n| *n != "main")
        .map(String::from)
        .or_else(|| std::env::args().next())
        .unwrap_or_else(|| "a test".into())
}

/// The skip line, as written.
pub fn line(test: &str, m: &Missing) -> String {
    format!("SKIPPED: {test} needs {} ({}; or {INSTALL_ALL} for every test's tools)", m.what, m.install)
}

/// Report a skip: to stderr, uncaptured, and to `$TELEOP_SKIPS` when set.
pub fn skip(m: &Missing) {
    report(&line(&test_name(), m));
}

/// Report that a part of a test is skipped (the rest ran and was judged).
pub fn skip_part(part: &str, m: &Missing) {
    report(&line(&format!("{} ({part})", test_name()), m));
}

/// A test that does not judge for a reason that is not a missing tool (the host cannot keep a
/// rate, a data set beside the clone is absent): reported the same way, so that it is counted.
pub fn not_judged(why: &str) {
    report(&format!("SKIPPED: {} not judged: {why}", test_name()));
}

thread_local! {
    /// Where this thread's skip lines go instead, while a unit test below holds them.
    static HELD: std::cell::RefCell<Option<Vec<String>>> = const { std::cell::RefCell::new(None) };
}

fn report(line: &str) {
    if HELD.with(|h| h.borrow_mut().as_mut().map(|v| v.push(line.to_string())).is_some()) {
        return;
    }
    // one write of the whole line, newline included: `writeln!` writes the line and its newline
    // apart, and two tests skipping at once interleaved them into one line of the skip file
    // (which `.ci/run`'s count then did not find in the output)
    let whole = format!("{line}\n");
    // std::io::stderr() directly: libtest captures the print macros, not the handle
    let _ = std::io::stderr().lock().write_all(whole.as_bytes());
    if let Some(path) = std::env::var_os("TELEOP_SKIPS") {
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
            let _ = f.write_all(whole.as_bytes());
        }
    }
}

/// Return from the test (skipping it, reported) unless every check passes; the checks run in
/// order and the first that fails is named.
#[macro_export]
macro_rules! need {
    ($($check:expr),+ $(,)?) => {
        $(
            if let Err(m) = $check {
                $crate::skip(&m);
                return;
            }
        )+
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_module_is_named_with_its_package() {
        let e = python(&["json", "surely_no_such_module_x1", "pinocchio_surely_not"]).unwrap_err();
        if e.what.starts_with("python3 (") {
            return; // no python3 at all: named as such
        }
        assert_eq!(e.what, "python3 modules surely_no_such_module_x1, pinocchio_surely_not");
        assert_eq!(e.install, "pip install surely_no_such_module_x1 pinocchio_surely_not");
        assert_eq!(pip_package("pinocchio"), "pin");
        assert_eq!(pip_package("zenoh.ext"), "eclipse-zenoh==1.10.2");
    }

    #[test]
    fn a_missing_program_and_file_are_named() {
        let e = program("surely-no-such-program-x1", &[], "nothing").unwrap_err();
        assert!(e.what.starts_with("surely-no-such-program-x1 ("), "{e:?}");
        assert_eq!(e.install, "apt-get install nothing");
        assert!(file(Path::new("/surely/not/here"), "x").is_err());
        assert!(file(Path::new("/"), "x").is_ok());
    }

    #[test]
    fn the_line_names_the_test_what_and_how() {
        let m = Missing { what: "python3 module numpy".into(), install: "pip install numpy".into() };
        assert_eq!(
            line("t::x", &m),
            "SKIPPED: t::x needs python3 module numpy (pip install numpy; or deploy/install-test-tools.sh for every test's tools)"
        );
        assert_eq!(test_name(), "tests::the_line_names_the_test_what_and_how");
    }

    #[test]
    fn need_returns_at_the_first_missing_check_and_logs_it() {
        HELD.with(|h| *h.borrow_mut() = Some(Vec::new()));
        let mut reached = 0;
        let mut body = || {
            need!(Ok::<(), Missing>(()));
            reached += 1;
            need!(Err::<(), Missing>(Missing { what: "w".into(), install: "i".into() }));
            reached += 1;
        };
        body();
        let held = HELD.with(|h| h.borrow_mut().take()).unwrap();
        assert_eq!(reached, 1);
        assert_eq!(held.len(), 1, "{held:?}");
        let text = &held[0];
        assert!(
            text.starts_with("SKIPPED: tests::need_returns_at_the_first_missing_check_and_logs_it needs w (i;"),
            "{text}"
        );
    }
}
