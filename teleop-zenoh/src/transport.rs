//! One set of transport flags for every binary (stations, arms, the router), and the zenoh
//! session opened from them: mode, endpoints, scouting, and mutual TLS from the lab's files.

use crate::net::NetError;
use std::path::{Path, PathBuf};
use zenoh::Wait;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum Mode {
    /// No router needed: the processes connect to each other.
    #[default]
    Peer,
    /// Through one router (its site's), given with --connect.
    Client,
    /// Route for the clients of a site and to the other site's router (`teleop-router`).
    Router,
}

/// The link lease, ms (zenoh's default is 10 000): a peer that vanishes without closing its link
/// (a killed router on QUIC, a cut cable) is noticed after this long. 3 s outlives a 2 s
/// partition and brings a restarted router's clients back within seconds.
pub const LEASE_MS: u64 = 3_000;

/// How long a client waits for its router at start before giving up, ms.
pub const CLIENT_CONNECT_TIMEOUT_MS: i64 = 20_000;

/// Transport flags shared by every binary.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TransportArgs {
    /// Endpoints to connect to, e.g. `tcp/192.168.1.10:7447` or `quic/router-remote:7447`
    /// (repeatable). A `quic/` endpoint gets `mixed_rel=1` unless it says otherwise: the
    /// newest-wins streams then ride unreliable datagrams beside the reliable stream.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoints to listen on (default in peer mode: `tcp/127.0.0.1:0`, loopback only).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// `peer` (no router needed), `client` (through the router given with --connect) or `router`.
    #[arg(long, value_enum, default_value = "peer")]
    pub mode: Mode,
    /// Turn UDP multicast and gossip scouting off: only the explicit --connect endpoints are
    /// used (needed on Docker networks; the processes then form the mesh you give them).
    #[arg(long)]
    pub no_multicast_scouting: bool,
    /// TLS: the lab CA's certificate (PEM). With --tls-cert and --tls-key, links are mutual TLS:
    /// this process shows its certificate and accepts only peers whose certificate the CA signed.
    #[arg(long, value_name = "FILE")]
    pub tls_ca: Option<PathBuf>,
    /// TLS: this process's certificate (PEM, signed by the lab CA; its common name is its identity).
    #[arg(long, value_name = "FILE", requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// TLS: this process's private key (PEM).
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// A zenoh JSON5 config file; the flags above are applied on top of it.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
}

fn json_list(v: &[String]) -> String {
    let items: Vec<String> = v.iter().map(|e| format!("{:?}", with_datagrams(e))).collect();
    format!("[{}]", items.join(","))
}

/// A `quic/` endpoint that does not say `mixed_rel` gets `mixed_rel=1`: one QUIC connection with
/// a reliable stream (commands, status) and unreliable datagrams beside it (the newest-wins
/// streams, `protocol::Delivery::Newest`), both under the same TLS. An endpoint that says
/// `mixed_rel=0` is kept: its best-effort messages then ride the reliable stream. Every `quic/`
/// endpoint also gets a fixed congestion window unless it names one (`fixed_window`, the
/// vendored link's one patch). Other protocols are unchanged.
pub fn with_datagrams(endpoint: &str) -> String {
    if !endpoint.starts_with("quic/") {
        return endpoint.to_string();
    }
    let (head, config) = match endpoint.find('#') {
        Some(i) => endpoint.split_at(i),
        None => (endpoint, ""),
    };
    let head = if head.contains("mixed_rel=") {
        head.to_string()
    } else {
        format!("{head}{}mixed_rel=1", if head.contains('?') { ";" } else { "?" })
    };
    // a fixed congestion window (the vendored link's patch, vendor/README.md): QUIC datagrams
    // are congestion controlled, and quinn's Cubic held a 30 kB/s pose stream under 5 % loss
    // below its rate and queued it for seconds in a 1 MiB datagram buffer
    let config = if config.contains("fixed_window=") {
        config.to_string()
    } else if config.is_empty() {
        format!("#fixed_window={FIXED_WINDOW_PACKETS}")
    } else {
        format!("{config};fixed_window={FIXED_WINDOW_PACKETS}")
    };
    format!("{head}{config}")
}

/// The fixed congestion window of the adapter's QUIC links, packets of 1200 bytes (300 kB): a
/// pair's poses both ways are about 36 kB/s, so 16 pairs at a 1 s round trip fit in flight;
/// the datagram send buffer is a quarter of it (the queue a burst may build).
pub const FIXED_WINDOW_PACKETS: u32 = 256;

fn existing(flag: &str, p: &Path) -> Result<String, NetError> {
    if !p.is_file() {
        return Err(NetError::Config { what: flag.into(), message: format!("no such file: {}", p.display()) });
    }
    Ok(format!("{:?}", p.display().to_string()))
}

impl TransportArgs {
    pub fn config(&self) -> Result<zenoh::Config, NetError> {
        let err = |what: &str, e: zenoh::Error| NetError::Config { what: what.into(), message: e.to_string() };
        let mut cfg = match &self.zenoh_config {
            Some(p) => zenoh::Config::from_file(p).map_err(|e| err(&p.display().to_string(), e))?,
            None => zenoh::Config::default(),
        };
        let mode = match self.mode {
            Mode::Peer => "\"peer\"",
            Mode::Client => "\"client\"",
            Mode::Router => "\"router\"",
        };
        cfg.insert_json5("mode", mode).map_err(|e| err("mode", e))?;
        if !self.connect.is_empty() {
            cfg.insert_json5("connect/endpoints", &json_list(&self.connect)).map_err(|e| err("--connect", e))?;
        }
        if self.mode == Mode::Client {
            // a client started before its router waits for it (and fails, by name, if it never comes)
            cfg.insert_json5("connect/timeout_ms", &CLIENT_CONNECT_TIMEOUT_MS.to_string())
                .map_err(|e| err("connect/timeout_ms", e))?;
        }
        let listen = if self.listen.is_empty() && self.zenoh_config.is_none() && self.mode == Mode::Peer {
            vec!["tcp/127.0.0.1:0".to_string()]
        } else {
            self.listen.clone()
        };
        if !listen.is_empty() {
            cfg.insert_json5("listen/endpoints", &json_list(&listen)).map_err(|e| err("--listen", e))?;
        }
        if self.no_multicast_scouting {
            cfg.insert_json5("scouting/multicast/enabled", "false").map_err(|e| err("--no-multicast-scouting", e))?;
            cfg.insert_json5("scouting/gossip/enabled", "false").map_err(|e| err("--no-multicast-scouting", e))?;
        }
        if self.zenoh_config.is_none() {
            cfg.insert_json5("transport/link/tx/lease", &LEASE_MS.to_string())
                .map_err(|e| err("transport/link/tx/lease", e))?;
        }
        self.tls(&mut cfg)?;
        Ok(cfg)
    }

    fn tls(&self, cfg: &mut zenoh::Config) -> Result<(), NetError> {
        let set = |cfg: &mut zenoh::Config, key: &str, flag: &str, v: &str| {
            cfg.insert_json5(&format!("transport/link/tls/{key}"), v)
                .map_err(|e| NetError::Config { what: flag.into(), message: e.to_string() })
        };
        if let Some(ca) = &self.tls_ca {
            set(cfg, "root_ca_certificate", "--tls-ca", &existing("--tls-ca", ca)?)?;
        }
        match (&self.tls_cert, &self.tls_key) {
            (Some(cert), Some(key)) => {
                if self.tls_ca.is_none() {
                    return Err(NetError::Config {
                        what: "--tls-cert".into(),
                        message: "mutual TLS needs the lab CA too (--tls-ca)".into(),
                    });
                }
                let (c, k) = (existing("--tls-cert", cert)?, existing("--tls-key", key)?);
                for (name, v) in [
                    ("listen_certificate", &c),
                    ("listen_private_key", &k),
                    ("connect_certificate", &c),
                    ("connect_private_key", &k),
                ] {
                    set(cfg, name, "--tls-cert", v)?;
                }
                set(cfg, "enable_mtls", "--tls-cert", "true")?;
            }
            (None, None) => {}
            _ => {
                return Err(NetError::Config {
                    what: "--tls-cert/--tls-key".into(),
                    message: "give both or neither".into(),
                })
            }
        }
        Ok(())
    }

    pub fn open(&self) -> Result<zenoh::Session, NetError> {
        zenoh::open(self.config()?).wait().map_err(|e| NetError::Open(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_listens_on_loopback_only() {
        let a = TransportArgs::default();
        let cfg = a.config().unwrap();
        let listen = cfg.get_json("listen/endpoints").unwrap();
        assert!(listen.contains("127.0.0.1"), "{listen}");
    }

    #[test]
    fn bad_endpoint_and_file_are_named() {
        let a = TransportArgs { zenoh_config: Some("/nonexistent/z.json5".into()), ..Default::default() };
        let e = a.config().unwrap_err().to_string();
        assert!(e.contains("/nonexistent/z.json5"), "{e}");
        let a = TransportArgs { connect: vec!["not an endpoint".into()], ..Default::default() };
        let e = a.config().map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("--connect"), "{e}");
    }

    #[test]
    fn quic_endpoints_carry_datagrams_unless_told_not_to() {
        assert_eq!(with_datagrams("quic/link:7447"), "quic/link:7447?mixed_rel=1#fixed_window=256");
        assert_eq!(with_datagrams("quic/a:1?multistream=0"), "quic/a:1?multistream=0;mixed_rel=1#fixed_window=256");
        assert_eq!(with_datagrams("quic/a:1#iface=eth0"), "quic/a:1?mixed_rel=1#iface=eth0;fixed_window=256");
        assert_eq!(with_datagrams("quic/a:1?mixed_rel=0"), "quic/a:1?mixed_rel=0#fixed_window=256");
        assert_eq!(with_datagrams("quic/a:1#fixed_window=8"), "quic/a:1?mixed_rel=1#fixed_window=8");
        assert_eq!(with_datagrams("tcp/127.0.0.1:0"), "tcp/127.0.0.1:0");
        let a = TransportArgs { listen: vec!["quic/127.0.0.1:0".into()], ..Default::default() };
        let listen = a.config().unwrap().get_json("listen/endpoints").unwrap();
        assert!(listen.contains("mixed_rel=1"), "{listen}");
    }

    #[test]
    fn tls_files_are_checked_by_flag() {
        let a = TransportArgs { tls_ca: Some("/nonexistent/ca.pem".into()), ..Default::default() };
        let e = a.config().map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("--tls-ca") && e.contains("/nonexistent/ca.pem"), "{e}");
        let a = TransportArgs { tls_cert: Some("c.pem".into()), tls_key: Some("k.pem".into()), ..Default::default() };
        let e = a.config().map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("--tls-ca"), "{e}");
        let a = TransportArgs { tls_cert: Some("c.pem".into()), ..Default::default() };
        assert!(a.config().map(|_| ()).unwrap_err().to_string().contains("both or neither"));
    }
}
