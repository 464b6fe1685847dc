//! `teleop-ros2`: a session's two arms as ROS 2 topics over rmw_zenoh, without ROS. It
//! subscribes to the session's own keys (measurements, setpoints, statuses, telemetry, the
//! simulator's ground truth), publishes them on rmw_zenoh's keys with its liveliness tokens and
//! attachments, and turns a `std_msgs/Bool` on `/clutch` into the session's clutch command.
//! With `--live ADDR` it also serves the same data over the Foxglove WebSocket protocol
//! ([`live`], [`view`]). Topics: README "ROS 2 and Foxglove"; the pure conversions in [`convert`].

mod bridge;
mod convert;
mod live;
mod view;

use clap::Parser;

#[derive(Debug, Parser)]
#[command(name = "teleop-ros2", about = "A teleoperation session as ROS 2 topics over rmw_zenoh (Jazzy)")]
pub struct Args {
    /// The session to bridge (the `teleop/<session>/…` keys).
    #[arg(long)]
    pub session: String,
    /// The ROS domain id of the published keys and tokens.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=232))]
    pub domain: u32,
    /// The ROS 2 distribution whose rmw_zenoh wire format to speak. Only `jazzy` (rmw_zenoh
    /// 0.2 and later, type hashes RIHS01) is built; another is refused by name.
    #[arg(long, default_value = "jazzy")]
    pub distro: String,
    /// The arm each station drives (the `left`/`right` keys of the session).
    #[arg(long, default_value = "left")]
    pub master_arm: itasc::pr2::Side,
    #[arg(long, default_value = "right")]
    pub slave_arm: itasc::pr2::Side,
    /// The robot each station drives: a shipped profile (pr2-left, pr2-right, panda) or a
    /// profile file (docs/robot-profiles.md). It names the joints, `/tf`'s chain and the URDF on
    /// `/robot_description`. Default: the PR2 arm of the station's side.
    #[arg(long, value_name = "NAME|FILE")]
    pub master_robot: Option<String>,
    #[arg(long, value_name = "NAME|FILE")]
    pub slave_robot: Option<String>,
    /// The run's epoch (Unix s) to stamp with; absent: read from the session's epoch tokens.
    #[arg(long)]
    pub epoch_unix: Option<f64>,
    /// Stop after this many seconds (0: until Ctrl-C).
    #[arg(long, default_value_t = 0.0)]
    pub duration: f64,
    /// Also serve the live view (the Foxglove WebSocket protocol) on this address, e.g.
    /// `127.0.0.1:8765`. It has no authentication: bind beyond loopback only on a trusted network.
    #[arg(long, value_name = "ADDR")]
    pub live: Option<String>,
    /// The object to show in the live view's `/scene`: a point on its face and the face's
    /// normal in the slave arm's base, and its stiffness (`px,py,pz,nx,ny,nz,k`).
    #[arg(long, value_name = "P,N,K")]
    pub object: Option<view::ObjectArg>,
    /// Write the counters (JSON) here on exit.
    #[arg(long)]
    pub report: Option<std::path::PathBuf>,
    /// Get SIGTERM when the parent process dies (Linux; the launcher passes it).
    #[arg(long)]
    pub die_with_parent: bool,
    #[command(flatten)]
    pub transport: teleop_zenoh::TransportArgs,
}

fn main() -> anyhow::Result<()> {
    teleop_zenoh::cli::init_logging();
    let args = Args::parse();
    if let Err(e) = bridge::run(&args) {
        eprintln!("teleop-ros2: {e:#}");
        std::process::exit(2);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn another_distribution_and_a_bad_session_are_refused_by_name() {
        let args = Args::parse_from(["teleop-ros2", "--session", "lab", "--distro", "humble"]);
        let e = format!("{:#}", bridge::run(&args).unwrap_err());
        assert!(e.contains("--distro humble") && e.contains("jazzy"), "{e}");
        let args = Args::parse_from(["teleop-ros2", "--session", "a/b"]);
        let e = format!("{:#}", bridge::run(&args).unwrap_err());
        assert!(e.contains("--session") && e.contains("a/b"), "{e}");
        assert!(Args::try_parse_from(["teleop-ros2", "--session", "lab", "--domain", "300"]).is_err());
    }

    #[test]
    fn an_arm_of_a_robot_profile() {
        // the default: the PR2 arm of each side, the joints of its model
        let arms = bridge::arms_of(&Args::parse_from(["teleop-ros2", "--session", "lab"])).unwrap();
        assert_eq!(arms[0].model.joint_names(), itasc::pr2::arm(itasc::pr2::Side::Left).joint_names());
        assert_eq!(arms[1].model.joint_names(), itasc::pr2::arm(itasc::pr2::Side::Right).joint_names());
        // a Panda master: its joints and its own chain in /tf
        let args = Args::parse_from(["teleop-ros2", "--session", "lab", "--master-robot", "panda"]);
        let arms = bridge::arms_of(&args).unwrap();
        let names: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
        assert_eq!(arms[0].model.joint_names(), names);
        let m =
            protocol::JointMeasurement { seq: 1, t: 0.0, qr: vec![0.0; 7], qr_dot: vec![0.0; 7], tau: vec![0.0; 7] };
        let tf = arms[0].tf(0.0, &m);
        assert!(tf.transforms.iter().any(|t| t.child_frame_id == "master/panda_link7"), "{:?}", tf.transforms.len());
        // a robot that is not there is refused with its flag
        let args = Args::parse_from(["teleop-ros2", "--session", "lab", "--master-robot", "no-such-robot"]);
        let e = format!("{:#}", bridge::run(&args).unwrap_err());
        assert!(e.contains("--master-robot no-such-robot"), "{e}");
    }
}
