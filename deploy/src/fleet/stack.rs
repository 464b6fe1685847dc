//! The fleet's compose file: `deploy/compose.yaml`'s two sites, routers and link, with N pairs'
//! four processes instead of one (services `pNN-sim-arm-left` ...), each pair's files in its own
//! folder. Every pair's process presents its role's certificate: the routers' access control
//! is by role (`teleop/*/master/**` for `master-station`), and the sessions keep the pairs apart.

use link::lane::LinkSettings;
use std::fmt::Write;
use std::path::Path;

/// `(process, site)` of a pair's four processes (a service is `pNN-<process>`).
pub const ROLES: [(&str, &str); 4] = [
    ("sim-arm-left", "operator"),
    ("master-station", "operator"),
    ("sim-arm-right", "remote"),
    ("slave-station", "remote"),
];

pub fn service(pair: usize, process: &str) -> String {
    format!("p{pair:02}-{process}")
}

/// Whether `name` is a pair's service (`pNN-...`), not a router's or the link's.
pub fn is_pair_service(name: &str) -> bool {
    let b = name.as_bytes();
    b.len() > 4 && b[0] == b'p' && b[1].is_ascii_digit() && b[2].is_ascii_digit() && b[3] == b'-'
}

/// Everything a fleet's compose file needs.
pub struct StackFiles<'a> {
    pub pairs: usize,
    /// The run's processes folder (the routers' and the link's files), and each pair's in it.
    pub run_dir: &'a Path,
    pub pair_dir: &'a dyn Fn(usize) -> std::path::PathBuf,
    pub certs: &'a Path,
    pub uid_gid: (u32, u32),
    pub rust_log: &'a str,
    pub link: LinkSettings,
    pub link_seed: u64,
    pub epoch_unix: f64,
    /// The loops' and the routers' `SCHED_FIFO` priorities, as `teleop compose` asks for them
    /// (`cap_add: SYS_NICE`; a host that refuses is logged and reported as priority 0).
    pub realtime: setup::config::RealtimeSettings,
}

fn image(process: &str) -> &'static str {
    if process.starts_with("sim-arm") {
        "sim-arm"
    } else if process.starts_with("master") {
        "master-station"
    } else {
        "slave-station"
    }
}

impl StackFiles<'_> {
    fn common(&self, out: &mut String, data: &Path) {
        let (u, g) = self.uid_gid;
        let _ = write!(
            out,
            "    user: \"{u}:{g}\"\n    cap_add: [SYS_NICE]\n    environment:\n      RUST_LOG: \"{}\"\n    volumes:\n      - \"{}:/data\"\n      - \"{}:/certs:ro\"\n",
            self.rust_log,
            data.display(),
            self.certs.display()
        );
    }

    fn tls(name: &str) -> String {
        format!("--tls-ca, /certs/ca.pem, --tls-cert, /certs/{name}.pem, --tls-key, /certs/{name}.key")
    }

    /// The compose file's text.
    pub fn yaml(&self) -> String {
        let mut y =
            String::from("# teleop fleet: generated for one run (see deploy/compose.yaml for the layout)\nservices:\n");
        let run = self.run_dir;
        y += "  router-operator:\n";
        self.common(&mut y, run);
        let _ = writeln!(
            y,
            "    image: itasc-teleop/router:latest\n    command: [--site, operator, --rt-priority, \"{}\", --listen, \"quic/0.0.0.0:7447\", --no-multicast-scouting, {}]\n    networks: [operator, wan]",
            self.realtime.router(),
            Self::tls("router-operator")
        );
        let l = &self.link;
        y += "  link:\n";
        self.common(&mut y, run);
        let _ = writeln!(
            y,
            "    image: itasc-teleop/link:latest\n    command: [run, --udp, --listen, \"0.0.0.0:7447\", --upstream, \"router-operator:7447\", --control, \"127.0.0.1:7070\", \
             --delay-ms, \"{}\", --jitter-ms, \"{}\", --loss, \"{}\", --rate-kbps, \"{}\", --seed, \"{}\", --epoch-unix, \"{:.3}\", \
             --schedule, /data/link.schedule, --report, /data/link.json]\n    networks: [wan]\n    depends_on: [router-operator]",
            l.delay_ms, l.jitter_ms, l.loss, l.rate_kbps, self.link_seed, self.epoch_unix
        );
        y += "  router-remote:\n";
        self.common(&mut y, run);
        let _ = writeln!(
            y,
            "    image: itasc-teleop/router:latest\n    command: [--site, remote, --rt-priority, \"{}\", --listen, \"quic/0.0.0.0:7447\", --connect, \"quic/link:7447\", --no-multicast-scouting, {}]\n    networks: [remote, wan]\n    depends_on: [link]",
            self.realtime.router(),
            Self::tls("router-remote")
        );
        for pair in 0..self.pairs {
            let dir = (self.pair_dir)(pair);
            for (process, site) in ROLES {
                let _ = writeln!(y, "  {}:", service(pair, process));
                self.common(&mut y, &dir);
                let _ = writeln!(
                    y,
                    "    image: itasc-teleop/{}:latest\n    command: [--config, /data/{process}.toml, --trace, /data/{process}.csv, --report, /data/{process}.json, \
                     --rt-priority, \"{}\", --mode, client, --connect, \"quic/router-{site}:7447\", --no-multicast-scouting, {}]\n    networks: [{site}]\n    depends_on: [router-{site}]",
                    image(process),
                    self.realtime.loop_priority(process.starts_with("sim-arm")),
                    Self::tls(process)
                );
            }
        }
        y + "networks:\n  operator:\n    internal: true\n  remote:\n    internal: true\n  wan:\n    internal: true\n"
    }

    /// Every service's name.
    pub fn services(&self) -> Vec<String> {
        let mut v: Vec<String> = ["router-operator", "link", "router-remote"].map(String::from).to_vec();
        for pair in 0..self.pairs {
            v.extend(ROLES.iter().map(|(p, _)| service(pair, p)));
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_pairs_make_eleven_services_with_their_own_folders() {
        let dir = |i: usize| Path::new("/run/p").join(format!("pair-{i:02}"));
        let f = StackFiles {
            pairs: 2,
            run_dir: Path::new("/run/p"),
            pair_dir: &dir,
            certs: Path::new("/certs-dir"),
            uid_gid: (1, 2),
            rust_log: "warn",
            link: LinkSettings { delay_ms: 20.0, ..Default::default() },
            link_seed: 3,
            epoch_unix: 1.5,
            realtime: setup::config::RealtimeSettings::default(),
        };
        let y = f.yaml();
        assert_eq!(f.services().len(), 11);
        assert_eq!(f.services().iter().filter(|s| is_pair_service(s)).count(), 8);
        for s in f.services() {
            assert!(y.contains(&format!("\n  {s}:\n")), "{s} missing");
        }
        assert!(y.contains("\"/run/p/pair-01:/data\""));
        assert!(y.contains("--delay-ms, \"20\""));
        assert!(y.contains("/certs/slave-station.pem"));
        assert_eq!(y.matches("internal: true").count(), 3, "every network stays internal");
        // real-time where the host allows it: routers above the stations, arms above both
        assert_eq!(y.matches("cap_add: [SYS_NICE]").count(), 11);
        assert_eq!(y.matches("--rt-priority, \"25\"").count(), 2, "the routers");
        assert_eq!(y.matches("--rt-priority, \"30\"").count(), 4, "the arms");
        assert_eq!(y.matches("--rt-priority, \"20\"").count(), 4, "the stations");
    }
}
