//! `teleop run`'s flags and the request they make.

use super::ConfigArgs;
use setup::{RunRequest, Scenario};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RunArgs {
    pub scenario: Scenario,
    /// Run both stations, both arms and the pose channel in one process in virtual time
    /// (default: the real processes over Zenoh on loopback, in real time).
    #[arg(long)]
    pub in_process: bool,
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Controller rate and arm interface rate, Hz.
    #[arg(long, value_name = "R")]
    pub rate_hz: Option<f64>,
    /// The injected application channel on each station's incoming poses, both directions:
    /// one-way latency, ms (`channel.to_slave.latency_ms`, `channel.to_master.latency_ms`).
    #[arg(long, value_name = "L")]
    pub channel_latency_ms: Option<f64>,
    /// The channel's jitter, ms (uniform on [L - J, L + J], clipped at 0).
    #[arg(long, value_name = "J")]
    pub channel_jitter_ms: Option<f64>,
    /// The channel's probability that a pose message is lost.
    #[arg(long, value_name = "P")]
    pub channel_loss: Option<f64>,
    /// The channel's random seed.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    #[command(flatten)]
    pub cfg: ConfigArgs,
    /// Output folder (default: a fresh folder under runs/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also run the ROS 2 bridge (`teleop-ros2`, rmw_zenoh Jazzy), listening on this
    /// loopback port (0: a free one); README "ROS 2 and Foxglove".
    #[arg(long, value_name = "PORT")]
    pub ros2: Option<u16>,
    /// Run the ROS 2 bridge connected to this rmw_zenoh router (`rmw_zenohd`), e.g.
    /// `tcp/127.0.0.1:7447`.
    #[arg(long, value_name = "ENDPOINT")]
    pub ros2_router: Option<String>,
    /// Serve the live view (Foxglove WebSocket) while the processes run, on ADDR
    /// (default 127.0.0.1:8765; no authentication, so loopback unless you say otherwise).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = deploy::processes::LIVE_DEFAULT)]
    pub live: Option<String>,
    /// What stands in for the arms' hardware: `mujoco` (both arms in MuJoCo, as ros2_control
    /// robots), `slave=mujoco`, `master=sim-arm,slave=mujoco`; `robot` for a real ros2_control
    /// arm the launcher does not start (`[hardware]`; README "Arms it did not write").
    #[arg(long, value_name = "ARMS", value_parser = arms_sets)]
    pub arms: Option<ArmsSets>,
    /// Print the whole summary.json at the end (default: a short summary, the folder and the
    /// plot to open first; summary.json is written either way).
    #[arg(long)]
    pub json: bool,
}

/// `--arms` as the `--set` arguments it stands for.
#[derive(Debug, Clone)]
pub struct ArmsSets(Vec<String>);

fn arms_sets(arg: &str) -> Result<ArmsSets, String> {
    setup::config::Hardware::sets_of(arg).map(ArmsSets)
}

impl RunArgs {
    pub fn request(self) -> RunRequest {
        let mut sets = self.cfg.sets;
        sets.extend(self.arms.map(|a| a.0).unwrap_or_default());
        RunRequest {
            scenario: self.scenario,
            driver: if self.in_process { setup::Driver::InProcess } else { setup::Driver::Processes },
            duration_s: self.duration,
            rate_hz: self.rate_hz,
            latency_ms: self.channel_latency_ms,
            jitter_ms: self.channel_jitter_ms,
            loss: self.channel_loss,
            seed: self.seed,
            config: self.cfg.config,
            sets,
            out: self.out,
            progress: true,
            ros2_port: self.ros2,
            live: self.live,
            ros2_router: self.ros2_router,
            console: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        run: RunArgs,
    }

    #[test]
    fn the_live_view_is_off_unless_asked_and_on_loopback_by_default() {
        let off = Wrap::parse_from(["teleop", "teleop"]).run.request();
        assert_eq!((off.live, off.ros2_port), (None, None));
        let on = Wrap::parse_from(["teleop", "teleop", "--live"]).run.request();
        assert_eq!(on.live.as_deref(), Some("127.0.0.1:8765"));
        let there = Wrap::parse_from(["teleop", "teleop", "--live", "0.0.0.0:9000"]).run.request();
        assert_eq!(there.live.as_deref(), Some("0.0.0.0:9000"));
    }

    #[test]
    fn arms_become_sets_after_the_others_and_a_bad_one_is_refused() {
        let r = Wrap::parse_from(["teleop", "teleop", "--set", "rate_hz=100", "--arms", "slave=mujoco"]).run.request();
        assert_eq!(r.sets, ["rate_hz=100", "hardware.slave=mujoco"]);
        let e = Wrap::try_parse_from(["teleop", "teleop", "--arms", "gazebo"]).err().expect("refused").to_string();
        assert!(e.contains("--arms gazebo"), "{e}");
    }
}
