//! What stands in for each arm's hardware when the launcher runs the processes (`[hardware]`,
//! `teleop run --arms`): the project's `sim-arm` (the default), a MuJoCo arm that behaves like a
//! ros2_control robot (`sim-mujoco/`, Python), or a real ros2_control robot the launcher does
//! not start (`robot`: its station's `driver` must be `ros2_control`).

use itasc::Invalid;
use serde::{Deserialize, Serialize};
use station::config::{ArmDriver, StationArm};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArmHardware {
    #[default]
    SimArm,
    Mujoco,
    Robot,
}

impl ArmHardware {
    pub fn name(self) -> &'static str {
        match self {
            ArmHardware::SimArm => "sim-arm",
            ArmHardware::Mujoco => "mujoco",
            ArmHardware::Robot => "robot",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Hardware {
    pub master: ArmHardware,
    pub slave: ArmHardware,
}

/// The ROS namespace a MuJoCo arm takes when its station's driver is left at its default.
pub fn mujoco_namespace(arm: &StationArm) -> String {
    format!("/{}", arm.side.name())
}

impl Hardware {
    /// A MuJoCo arm is driven over ros2_control: a station whose driver was left at `sim-arm`
    /// gets the ros2_control driver in the arm's namespace (`/right`).
    pub fn apply(&self, master: &mut StationArm, slave: &mut StationArm) {
        for (hw, arm) in [(self.master, master), (self.slave, slave)] {
            if hw == ArmHardware::Mujoco && arm.driver == ArmDriver::SimArm {
                arm.driver = ArmDriver::ros2_control(&mujoco_namespace(arm));
            }
        }
    }

    /// `sim-arm` needs the `sim-arm` driver, the others `ros2_control`.
    pub fn validate(&self, master: &StationArm, slave: &StationArm) -> Result<(), Invalid> {
        for (who, hw, arm) in [("master", self.master, master), ("slave", self.slave, slave)] {
            let ros = matches!(arm.driver, ArmDriver::Ros2Control { .. });
            if (hw == ArmHardware::SimArm) == ros {
                let need = if ros { "sim-arm" } else { "ros2_control" };
                return Err(Invalid::new(
                    format!("hardware.{who}"),
                    format!("'{}' needs {who}.driver.kind = \"{need}\"", hw.name()),
                ));
            }
        }
        Ok(())
    }

    /// `teleop run --arms`: `mujoco` (both arms), `slave=mujoco`, `master=sim-arm,slave=mujoco`;
    /// the `--set` arguments it stands for.
    pub fn sets_of(arg: &str) -> Result<Vec<String>, String> {
        let kinds = ["sim-arm", "mujoco", "robot"];
        let bad = |what: &str| format!("--arms {arg}: {what} (e.g. mujoco, slave=mujoco, master=sim-arm,slave=mujoco)");
        if kinds.contains(&arg) {
            return Ok(vec![format!("hardware.master={arg}"), format!("hardware.slave={arg}")]);
        }
        arg.split(',')
            .map(|part| {
                let (who, kind) = part.split_once('=').ok_or_else(|| bad(&format!("'{part}' is not WHO=KIND")))?;
                if !["master", "slave"].contains(&who) {
                    return Err(bad(&format!("'{who}' is neither master nor slave")));
                }
                if !kinds.contains(&kind) {
                    return Err(bad(&format!("'{kind}' is not one of {}", kinds.join(", "))));
                }
                Ok(format!("hardware.{who}={kind}"))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arms_flags_become_sets_and_bad_ones_are_named() {
        assert_eq!(Hardware::sets_of("mujoco").unwrap(), ["hardware.master=mujoco", "hardware.slave=mujoco"]);
        assert_eq!(Hardware::sets_of("slave=mujoco").unwrap(), ["hardware.slave=mujoco"]);
        assert!(Hardware::sets_of("slave=gazebo").unwrap_err().contains("'gazebo' is not one of"));
        assert!(Hardware::sets_of("arm=mujoco").unwrap_err().contains("'arm' is neither"));
    }

    #[test]
    fn a_mujoco_arm_gets_the_ros2_control_driver_and_a_robot_needs_one() {
        let (mut m, mut s) = (StationArm::paper(itasc::pr2::Side::Left), StationArm::paper(itasc::pr2::Side::Right));
        let hw = Hardware { master: ArmHardware::SimArm, slave: ArmHardware::Mujoco };
        hw.apply(&mut m, &mut s);
        assert_eq!((&m.driver, &s.driver), (&ArmDriver::SimArm, &ArmDriver::ros2_control("/right")));
        assert_eq!(hw.validate(&m, &s), Ok(()));
        let robot = Hardware { master: ArmHardware::Robot, slave: ArmHardware::SimArm };
        let e = robot.validate(&m, &StationArm::paper(itasc::pr2::Side::Right)).unwrap_err();
        assert_eq!(e.key, "hardware.master");
        assert!(e.to_string().contains("master.driver.kind = \"ros2_control\""), "{e}");
    }
}
