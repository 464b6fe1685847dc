//! Any text as a station's or an arm's process file (what `master-station`, `slave-station` and
//! `sim-arm` read): parse and validate. Errors, never panics. (Building the arm from a valid file
//! parses the URDF each time: 900 executions/s; left out.)
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(c) = toml::from_str::<station::StationProcessConfig>(text) {
        if c.validate().is_ok() {
            let _ = c.node_settings();
        }
    }
    if let Ok(c) = toml::from_str::<sim_arm::ArmProcessConfig>(text) {
        let _ = c.validate();
    }
});
