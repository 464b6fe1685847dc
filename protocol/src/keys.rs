//! Key expressions, built here only. Everything lives under `teleop/<session>/`, so that two
//! teleoperation pairs on one network never cross.
//!
//! | key | publisher → subscriber | message |
//! |---|---|---|
//! | `teleop/<s>/master/pose`, `teleop/<s>/slave/pose` | station → the other station | [`crate::PoseMsg`] |
//! | `teleop/<s>/<left\|right>/setpoint` | station → its sim-arm | [`crate::JointSetpoint`] |
//! | `teleop/<s>/<left\|right>/measurement` | sim-arm → its station | [`crate::JointMeasurement`] |
//! | `teleop/<s>/<master\|slave>/status` | station → anyone | [`crate::StationStatus`] |
//! | `teleop/<s>/alive/<name>` | liveliness token of each process | — |

use crate::Role;

pub const ROOT: &str = "teleop";

/// A session name must be one non-empty key chunk: no `/`, no wildcards, no `$`, printable.
pub fn check_session(session: &str) -> Result<(), String> {
    if session.is_empty() || session.len() > 64 {
        return Err(format!("session name '{session}' must have 1 to 64 characters"));
    }
    if let Some(c) = session.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_' || *c == '.')) {
        return Err(format!("session name '{session}' has '{c}': use letters, digits, '-', '_' or '.'"));
    }
    Ok(())
}

pub fn pose(session: &str, from: Role) -> String {
    format!("{ROOT}/{session}/{}/pose", from.name())
}

pub fn status(session: &str, station: Role) -> String {
    format!("{ROOT}/{session}/{}/status", station.name())
}

pub fn setpoint(session: &str, arm: &str) -> String {
    format!("{ROOT}/{session}/{arm}/setpoint")
}

pub fn measurement(session: &str, arm: &str) -> String {
    format!("{ROOT}/{session}/{arm}/measurement")
}

pub fn alive(session: &str, name: &str) -> String {
    format!("{ROOT}/{session}/alive/{name}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_namespaced() {
        assert_eq!(pose("s1", Role::Master), "teleop/s1/master/pose");
        assert_eq!(setpoint("s1", "right"), "teleop/s1/right/setpoint");
        assert_eq!(measurement("lab.a", "left"), "teleop/lab.a/left/measurement");
        assert_eq!(alive("s1", "slave-station"), "teleop/s1/alive/slave-station");
        assert_ne!(pose("a", Role::Slave), pose("b", Role::Slave));
    }

    #[test]
    fn bad_sessions_named() {
        assert!(check_session("ok-1_x.y").is_ok());
        for bad in ["", "a/b", "a*", "a$", "sp ace"] {
            assert!(check_session(bad).is_err(), "{bad}");
        }
    }
}
