//! What carries a station's joint interface: the project's `sim-arm` process (the default) or
//! any ros2_control robot over rmw_zenoh (`arm.driver.kind = "ros2_control"`), its
//! `/joint_states` in and a `JointGroupPositionController`'s `/<controller>/commands` out.

use itasc::Invalid;
use serde::{Deserialize, Serialize};

/// The arm's joint interface ([`crate::config::StationArm::driver`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", deny_unknown_fields)]
pub enum ArmDriver {
    /// The `sim-arm` process on the project's own keys (postcard).
    #[default]
    #[serde(rename = "sim-arm")]
    SimArm,
    /// A ros2_control robot (a real arm's driver, or `sim-mujoco`).
    #[serde(rename = "ros2_control")]
    Ros2Control {
        /// The position controller's name: commands go to `/<namespace>/<controller>/commands`.
        #[serde(default = "default_controller")]
        controller: String,
        /// The robot's namespace (`""`: the root, `/joint_states`).
        #[serde(default)]
        namespace: String,
        /// `ROS_DOMAIN_ID`.
        #[serde(default)]
        domain: u32,
        /// A zenoh endpoint of the ROS graph's router (`rmw_zenohd`, e.g. `tcp/127.0.0.1:7447`);
        /// unset: the station's own session carries the topics.
        #[serde(default)]
        router: Option<String>,
        /// Where the measured torque comes from.
        #[serde(default)]
        effort: Effort,
        /// How long the station waits at start for the first `/joint_states`, s.
        #[serde(default = "default_start_timeout")]
        start_timeout_s: f64,
        /// A command computed from a `/joint_states` older than this (ms, by the station's
        /// clock from its arrival) is not sent: the controller keeps the last one (it holds).
        #[serde(default = "default_max_age")]
        max_age_ms: f64,
    },
}

/// Where a ros2_control arm's measured torque comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Effort {
    /// `/joint_states`' `effort`: a robot that reports none is refused at start, by name.
    #[default]
    Measured,
    /// No effort on the wire: the station computes `τ = Kq (q_cmd − q)` from its own last
    /// command (the profile's `Kq`), and says so at start and in its report.
    ServoModel,
}

fn default_controller() -> String {
    "forward_position_controller".into()
}
fn default_start_timeout() -> f64 {
    10.0
}
fn default_max_age() -> f64 {
    30.0
}

impl ArmDriver {
    /// A ros2_control driver with the defaults, in `namespace`.
    pub fn ros2_control(namespace: &str) -> Self {
        ArmDriver::Ros2Control {
            controller: default_controller(),
            namespace: namespace.into(),
            domain: 0,
            router: None,
            effort: Effort::Measured,
            start_timeout_s: default_start_timeout(),
            max_age_ms: default_max_age(),
        }
    }

    /// Keys are named without the table (`driver.controller`).
    pub fn validate(&self) -> Result<(), Invalid> {
        let ArmDriver::Ros2Control { controller, namespace, start_timeout_s, max_age_ms, router, .. } = self else {
            return Ok(());
        };
        let name_ok = |s: &str| s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/');
        if controller.is_empty() || !name_ok(controller) || controller.contains('/') {
            return Err(Invalid::new(
                "driver.controller",
                format!("'{controller}' is not a ROS name (letters, digits, _)"),
            ));
        }
        if !name_ok(namespace) || namespace.contains("//") {
            return Err(Invalid::new("driver.namespace", format!("'{namespace}' is not a ROS namespace")));
        }
        if !(start_timeout_s.is_finite() && *start_timeout_s > 0.0) {
            return Err(Invalid::new("driver.start_timeout_s", format!("must be > 0, got {start_timeout_s}")));
        }
        if !(max_age_ms.is_finite() && *max_age_ms > 0.0) {
            return Err(Invalid::new("driver.max_age_ms", format!("must be > 0, got {max_age_ms}")));
        }
        if let Some(r) = router {
            if !r.contains('/') {
                return Err(Invalid::new(
                    "driver.router",
                    format!("'{r}' is not a zenoh endpoint (e.g. tcp/127.0.0.1:7447)"),
                ));
            }
        }
        Ok(())
    }

    /// The robot's topics: `/joint_states` and the controller's command topic.
    pub fn topics(&self) -> Option<(String, String)> {
        match self {
            ArmDriver::SimArm => None,
            ArmDriver::Ros2Control { controller, namespace, .. } => {
                let ns = namespace.trim_matches('/');
                let pre = if ns.is_empty() { String::new() } else { format!("/{ns}") };
                Some((format!("{pre}/joint_states"), format!("{pre}/{controller}/commands")))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_driver_reads_from_toml_with_defaults_and_refuses_bad_names() {
        let d: ArmDriver = toml::from_str("kind = \"ros2_control\"\nnamespace = \"/right\"").unwrap();
        assert_eq!(d, ArmDriver::ros2_control("/right"));
        assert_eq!(
            d.topics().unwrap(),
            ("/right/joint_states".into(), "/right/forward_position_controller/commands".into())
        );
        assert_eq!(ArmDriver::ros2_control("").topics().unwrap().0, "/joint_states");
        let e = toml::from_str::<ArmDriver>("kind = \"ros2_control\"\ncontroler = \"x\"").unwrap_err();
        assert!(e.to_string().contains("controler"), "{e}");
        let e = toml::from_str::<ArmDriver>("kind = \"gazebo\"").unwrap_err();
        assert!(e.to_string().contains("gazebo"), "{e}");
        let with = |f: &dyn Fn(&mut String, &mut Option<String>)| {
            let mut d = ArmDriver::ros2_control("");
            if let ArmDriver::Ros2Control { controller, router, .. } = &mut d {
                f(controller, router);
            }
            d.validate().unwrap_err().key
        };
        assert_eq!(with(&|c, _| *c = "a b".into()), "driver.controller");
        assert_eq!(with(&|_, r| *r = Some("localhost".into())), "driver.router");
        assert_eq!(ArmDriver::SimArm.validate(), Ok(()));
        let s: ArmDriver = toml::from_str("kind = \"sim-arm\"").unwrap();
        assert_eq!(s, ArmDriver::SimArm);
    }
}

/// What a ros2_control driver saw and did over a run (the station's report, `arm_driver`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DriverReport {
    pub joint_states_topic: String,
    pub command_topic: String,
    pub effort: Effort,
    /// `/joint_states` taken as measurements (at most one per period), and the ones between
    /// them not taken (a broadcaster faster than the station's rate).
    pub joint_states_taken: u64,
    pub joint_states_between: u64,
    /// Payloads that did not decode or did not fit the chain, and the newest reason.
    pub joint_states_rejected: u64,
    #[serde(default)]
    pub last_rejection: Option<String>,
    /// The commands: sent, withheld (stale or malformed) and limited in their step.
    pub commands: crate::guard::GuardCounts,
}
