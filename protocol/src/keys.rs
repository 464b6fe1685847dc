//! Key expressions, built here only. Everything lives under `teleop/<session>/`, so that two
//! teleoperation pairs on one network never cross.
//!
//! | key | publisher → subscriber | message |
//! |---|---|---|
//! | `teleop/<s>/master/pose`, `teleop/<s>/slave/pose` | station → the other station | [`crate::PoseMsg`] |
//! | `teleop/<s>/<left\|right>/setpoint` | station → its sim-arm | [`crate::JointSetpoint`] |
//! | `teleop/<s>/<left\|right>/measurement` | sim-arm → its station | [`crate::JointMeasurement`] |
//! | `teleop/<s>/<master\|slave>/status` | station → anyone | [`crate::StationStatus`] |
//! | `teleop/<s>/<master\|slave>/telemetry` | station → observers (the ROS 2 bridge) | [`crate::StationTelemetry`] |
//! | `teleop/<s>/<left\|right>/truth` | sim-arm → observers (simulation's ground truth) | [`crate::ArmTruth`] |
//! | `teleop/<s>/<left\|right>/hand` | a console → sim-arm (a live hand's target) | [`crate::HandTarget`] |
//! | `teleop/<s>/cmd/channel` | a console → both stations (the injected channel's setting) | [`crate::ChannelCmd`] |
//! | `teleop/<s>/cmd/passivity` | a console → both stations (the passivity scheme) | [`crate::PassivityCmd`] |
//! | `teleop/<s>/cmd/clutch` | any client (`teleop clutch`, a scenario's script) → both stations | [`crate::ClutchCmd`] |
//! | `teleop/<s>/alive/<name>` | liveliness token of each process | — |
//! | `teleop/<s>/clock/<name>/<start_ms>` | liveliness token: a process waiting for the run's epoch | — |
//! | `teleop/<s>/epoch/<epoch_ms>/<name>` | liveliness token: the epoch a process runs on | — |

use crate::Role;

pub const ROOT: &str = "teleop";

/// A session name that cannot be one key chunk.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BadSession {
    #[error("session name '{0}' must have 1 to 64 characters")]
    Length(String),
    #[error("session name '{0}' has '{1}': use letters, digits, '-', '_' or '.'")]
    Character(String, char),
}

/// A session name must be one non-empty key chunk: no `/`, no wildcards, no `$`, printable.
pub fn check_session(session: &str) -> Result<(), BadSession> {
    if session.is_empty() || session.len() > 64 {
        return Err(BadSession::Length(session.into()));
    }
    if let Some(c) = session.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_' || *c == '.')) {
        return Err(BadSession::Character(session.into(), c));
    }
    Ok(())
}

pub fn pose(session: &str, from: Role) -> String {
    format!("{ROOT}/{session}/{}/pose", from.name())
}

pub fn status(session: &str, station: Role) -> String {
    format!("{ROOT}/{session}/{}/status", station.name())
}

/// A station's force estimate, for observers.
pub fn telemetry(session: &str, station: Role) -> String {
    format!("{ROOT}/{session}/{}/telemetry", station.name())
}

/// An arm simulator's ground truth of the forces on its tool.
pub fn truth(session: &str, arm: &str) -> String {
    format!("{ROOT}/{session}/{arm}/truth")
}

/// The target of an arm's live hand (from an operator console).
pub fn hand(session: &str, arm: &str) -> String {
    format!("{ROOT}/{session}/{arm}/hand")
}

/// The injected channel's setting both stations of a session subscribe to.
pub fn channel(session: &str) -> String {
    format!("{ROOT}/{session}/cmd/channel")
}

pub fn passivity(session: &str) -> String {
    format!("{ROOT}/{session}/cmd/passivity")
}

/// The clutch command both stations of a session subscribe to.
pub fn clutch(session: &str) -> String {
    format!("{ROOT}/{session}/cmd/clutch")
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

/// Liveliness token of a process that started at `start_ms` (Unix ms) and waits for the epoch.
pub fn clock(session: &str, name: &str, start_ms: u64) -> String {
    format!("{ROOT}/{session}/clock/{name}/{start_ms}")
}

/// Liveliness token of a process that runs on the epoch `epoch_ms` (Unix ms).
pub fn epoch(session: &str, epoch_ms: u64, name: &str) -> String {
    format!("{ROOT}/{session}/epoch/{epoch_ms}/{name}")
}

/// Every clock token of a session.
pub fn clock_all(session: &str) -> String {
    format!("{ROOT}/{session}/clock/*/*")
}

/// Every epoch token of a session.
pub fn epoch_all(session: &str) -> String {
    format!("{ROOT}/{session}/epoch/*/*")
}

/// `(name, start_ms)` of a clock token key, or `None` for another key.
pub fn parse_clock(session: &str, key: &str) -> Option<(String, u64)> {
    let rest = key.strip_prefix(&format!("{ROOT}/{session}/clock/"))?;
    let (name, ms) = rest.split_once('/')?;
    Some((name.to_string(), ms.parse().ok()?))
}

/// `(epoch_ms, name)` of an epoch token key, or `None` for another key.
pub fn parse_epoch(session: &str, key: &str) -> Option<(u64, String)> {
    let rest = key.strip_prefix(&format!("{ROOT}/{session}/epoch/"))?;
    let (ms, name) = rest.split_once('/')?;
    Some((ms.parse().ok()?, name.to_string()))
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
        let c = clock("s1", "sim-arm-left", 1700000000123);
        assert_eq!(parse_clock("s1", &c), Some(("sim-arm-left".into(), 1700000000123)));
        assert_eq!(parse_clock("s2", &c), None);
        let e = epoch("s1", 42, "master-station");
        assert_eq!(parse_epoch("s1", &e), Some((42, "master-station".into())));
        assert_eq!(parse_epoch("s1", "teleop/s1/epoch/x/y"), None);
    }

    #[test]
    fn bad_sessions_named() {
        assert!(check_session("ok-1_x.y").is_ok());
        for bad in ["", "a/b", "a*", "a$", "sp ace"] {
            assert!(check_session(bad).is_err(), "{bad}");
        }
    }
}
