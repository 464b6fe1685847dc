//! Any text as `teleop`'s configuration: the first line as a `--set KEY=VALUE`, the rest as the
//! TOML file, then validation (`TeleopConfig::load`'s steps). Errors, never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let (set, file) = text.split_once('\n').unwrap_or((text, ""));
    let base = setup::TeleopConfig::default();
    if let Ok(c) = base.with_set(set) {
        let _ = c.validate();
    }
    if let Ok(c) = setup::TeleopConfig::from_toml("fuzz.toml", file) {
        if let Ok(c) = c.with_set(set) {
            let _ = c.validate();
        }
    }
});
