//! `teleop console`'s flags: a scenario as processes with its hand live, and the page.

use super::ConfigArgs;
use setup::{RunRequest, Scenario};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ConsoleArgs {
    /// The scenario whose arms, object and loops to drive (its hand script is replaced by yours).
    #[arg(default_value = "teleop")]
    pub scenario: Scenario,
    /// Where the page is served. The page has no authentication: bind beyond loopback only on
    /// a network you trust.
    #[arg(long, value_name = "ADDR", default_value = deploy::console::DEFAULT_BIND)]
    pub bind: String,
    /// The four nodes in this process, paced by the wall clock (no processes, no network),
    /// instead of the four processes over Zenoh.
    #[arg(long, conflicts_with = "compose")]
    pub in_process: bool,
    /// On the secured two-site compose stack (`teleop compose`'s), the console a client of the
    /// operator site's router with the `operator-console` identity.
    #[arg(long)]
    pub compose: bool,
    /// How long the run lasts, s (Ctrl-C stops earlier and writes what ran).
    #[arg(long, value_name = "S", default_value_t = 600.0)]
    pub duration: f64,
    #[command(flatten)]
    pub cfg: ConfigArgs,
    /// Output folder (default: a fresh folder under runs/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

impl ConsoleArgs {
    pub fn request(self) -> RunRequest {
        let mut sets = self.cfg.sets;
        sets.push("hand.live=true".into());
        let mut r = RunRequest::new(self.scenario);
        r.driver = match (self.in_process, self.compose) {
            (true, _) => setup::Driver::RealTime,
            (false, true) => setup::Driver::Compose,
            (false, false) => setup::Driver::Processes,
        };
        r.duration_s = Some(self.duration);
        r.config = self.cfg.config;
        r.sets = sets;
        r.out = self.out;
        r.progress = true;
        r.console = Some(self.bind);
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        console: ConsoleArgs,
    }

    #[test]
    fn the_page_binds_to_loopback_unless_asked_and_the_hand_is_live() {
        let r = Wrap::parse_from(["teleop"]).console.request();
        let bind: std::net::SocketAddr = r.console.as_deref().unwrap().parse().unwrap();
        assert!(bind.ip().is_loopback(), "{bind}");
        assert!(r.sets.contains(&"hand.live=true".to_string()) && r.driver == setup::Driver::Processes);
        let there = Wrap::parse_from(["teleop", "teleop", "--bind", "0.0.0.0:9000"]).console.request();
        assert_eq!(there.console.as_deref(), Some("0.0.0.0:9000"));
        assert_eq!(Wrap::parse_from(["teleop", "--in-process"]).console.request().driver, setup::Driver::RealTime);
        assert_eq!(Wrap::parse_from(["teleop", "--compose"]).console.request().driver, setup::Driver::Compose);
        assert!(Wrap::try_parse_from(["teleop", "--in-process", "--compose"]).is_err());
    }
}
