//! `teleop console`: a scenario with its hand driven by a person from a web page. The four
//! processes run as `teleop run` starts them, the master arm's hand live (`hand.live`); the
//! console is a client of the same session: it reads what the page shows from the session's
//! keys ([`view`]) and sends the page's inputs on them ([`Commands`]: the hand target, the
//! clutch, the injected channel, the passivity scheme), through the same seam as every other process. [`server`]
//! serves the page and its WebSocket; [`input`] reads what the page sends.

pub mod input;
pub mod local;
pub mod server;
pub mod view;

use anyhow::{Context, Result};
use itasc::Pose;
use nalgebra::Vector3;
use protocol::{keys, ChannelCmd, ClutchCmd, HandTarget, PassivityCmd};
use setup::config::TeleopConfig;
use setup::rig::Scenario;
use std::sync::Arc;
use teleop_zenoh::net::Outbox;
use view::{ArmView, Shared};

/// Where the console listens unless told: loopback (the page has no authentication).
pub const DEFAULT_BIND: &str = "127.0.0.1:8080";

/// What the page asks for, as the processes would get it on their keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Hand(HandTarget),
    Clutch(ClutchCmd),
    Channel(ChannelCmd),
    Passivity(PassivityCmd),
}

/// Where the page's inputs go: the session's keys (the processes, the compose stack), or the
/// in-process driver ([`local`]).
#[allow(clippy::large_enum_variant)] // one per console, never moved in a loop
pub enum Sink {
    Zenoh {
        hand: Outbox<HandTarget>,
        clutch: teleop_zenoh::clutch::ClutchSender,
        channel: Outbox<ChannelCmd>,
        passivity: Outbox<PassivityCmd>,
    },
    Local(std::sync::mpsc::Sender<Command>),
}

impl Sink {
    fn send(&mut self, c: Command) -> Result<()> {
        match self {
            Sink::Zenoh { hand, clutch, channel, passivity } => match c {
                Command::Hand(h) => hand.put(&h)?,
                Command::Clutch(k) => {
                    clutch.send(k.clutched)?;
                }
                Command::Channel(k) => channel.put(&k)?,
                Command::Passivity(k) => passivity.put(&k)?,
            },
            Sink::Local(tx) => tx.send(c).map_err(|_| anyhow::anyhow!("the run has ended"))?,
        }
        Ok(())
    }
}

/// The page's inputs onto the sink.
pub struct Commands {
    sink: Sink,
    /// The master's registration (its teleoperation frame in its base): a target in the
    /// teleoperation frame goes to the arm in its base.
    registration: Pose,
    /// The pair's settings: a passivity choice they would refuse is refused here, with the reason.
    teleop: station::config::TeleopSettings,
    seq: u64,
}

impl Commands {
    fn target(&mut self, seen: &Shared, p: [f64; 3], clamped: bool) -> Result<()> {
        self.seq += 1;
        let base = self.registration.r * Vector3::from(p);
        self.sink.send(Command::Hand(HandTarget { seq: self.seq, offset: base.into() }))?;
        if let Ok(mut s) = seen.lock() {
            s.target = p;
            s.clamped = clamped;
        }
        Ok(())
    }

    fn clutch(&mut self, seen: &Shared, on: bool) -> Result<()> {
        self.seq += 1;
        self.sink.send(Command::Clutch(ClutchCmd { seq: self.seq, clutched: on }))?;
        if let Ok(mut s) = seen.lock() {
            s.clutched = on;
        }
        Ok(())
    }

    /// The page shows what the stations' statuses then say, not what was asked.
    fn passivity(&mut self, scheme: protocol::PassivityScheme) -> Result<()> {
        self.teleop.allows(scheme).map_err(|e| anyhow::anyhow!("{e}"))?;
        self.seq += 1;
        self.sink.send(Command::Passivity(PassivityCmd { seq: self.seq, scheme }))
    }

    fn channel(&mut self, seen: &Shared, latency_ms: f64, jitter_ms: f64, loss: f64) -> Result<()> {
        self.seq += 1;
        self.sink.send(Command::Channel(ChannelCmd { seq: self.seq, latency_ms, jitter_ms, loss }))?;
        if let Ok(mut s) = seen.lock() {
            s.channel = [latency_ms, jitter_ms, loss];
        }
        Ok(())
    }
}

/// A running console: dropped, it stops serving and unsubscribes.
pub struct Console {
    pub addr: std::net::SocketAddr,
    hub: Arc<server::Hub>,
    /// The arms' frame facts (0 master, 1 slave), for a driver that feeds [`Console::seen`].
    pub views: [Arc<ArmView>; 2],
    _subs: Vec<teleop_zenoh::net::Inbox>,
    _z: Option<zenoh::Session>,
}

impl Drop for Console {
    fn drop(&mut self) {
        self.hub.stop.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

impl Console {
    pub fn refused(&self) -> u64 {
        self.hub.refused.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// What the page shows (the in-process driver writes it; the Zenoh console's subscriptions do).
    pub fn seen(&self) -> &Shared {
        &self.hub.seen
    }

    /// The page's recordings so far (run clock, s), one still open closed at `end`.
    pub fn recordings(&self, end: f64) -> Vec<[f64; 2]> {
        self.hub.seen.lock().map(|s| s.windows(end)).unwrap_or_default()
    }
}

/// Start the console on `bind` for the processes of `session` listening on `ports`.
pub fn start(
    bind: &str,
    sc: Scenario,
    cfg: &TeleopConfig,
    session: &str,
    ports: &[u16],
    clock: teleop_zenoh::RunClock,
) -> Result<Console> {
    let t = teleop_zenoh::TransportArgs {
        connect: ports.iter().map(|p| format!("tcp/127.0.0.1:{p}")).collect(),
        no_multicast_scouting: true,
        ..Default::default()
    };
    start_on(bind, sc, cfg, session, &t, clock)
}

/// Start the console on `bind` as a client of `session` through `transport` (the processes'
/// ports on loopback, or the compose stack's operator router).
pub fn start_on(
    bind: &str,
    sc: Scenario,
    cfg: &TeleopConfig,
    session: &str,
    transport: &teleop_zenoh::TransportArgs,
    clock: teleop_zenoh::RunClock,
) -> Result<Console> {
    let z = transport.open().context("the console's zenoh session")?;
    let sink = Sink::Zenoh {
        hand: Outbox::declare(&z, keys::hand(session, cfg.master.side.name()))?,
        clutch: teleop_zenoh::clutch::ClutchSender::open_on(&z, session)?,
        channel: Outbox::declare(&z, keys::channel(session))?,
        passivity: Outbox::declare(&z, keys::passivity(session))?,
    };
    let mut c = serve(bind, sc, cfg, sink)?;
    c._subs = view::subscribe(
        &z,
        session,
        [
            (cfg.master.side.name().to_string(), c.views[0].clone()),
            (cfg.slave.side.name().to_string(), c.views[1].clone()),
        ],
        clock,
        &c.hub.seen,
    )?;
    c._z = Some(z);
    Ok(c)
}

/// Serve the page on `bind`, its inputs into `sink`; nothing feeds what it shows yet.
pub fn serve(bind: &str, sc: Scenario, cfg: &TeleopConfig, sink: Sink) -> Result<Console> {
    let view = |arm: &station::config::StationArm| -> Result<Arc<ArmView>> {
        Ok(Arc::new(ArmView { model: arm.profile()?.model, registration: arm.registration.pose() }))
    };
    let m = view(&cfg.master)?;
    let s = view(&cfg.slave)?;
    let anchor = {
        let q0 = nalgebra::DVector::from_column_slice(&cfg.master.q0);
        let p = m.model.fk(&q0).p;
        m.registration.inverse().compose(&Pose::from_translation(p)).p.into()
    };
    let object = if sc.has_slave() {
        let o = setup::rig::slave_object(sc, cfg, &s.model)?;
        let reg_inv = s.registration.inverse();
        let p = reg_inv.compose(&Pose::from_translation(Vector3::from(o.point))).p;
        let n = reg_inv.r * Vector3::from(o.normal);
        Some((p.into(), n.into()))
    } else {
        None
    };
    let seen = Shared::default();
    if let Ok(mut g) = seen.lock() {
        let c = &cfg.channel.to_slave;
        g.channel = [c.latency_ms, c.jitter_ms, c.loss];
    }
    let commands = Commands { sink, registration: m.registration, teleop: cfg.teleop, seq: 0 };
    let hub = Arc::new(server::Hub::new(seen, commands, cfg.hand.grasp.k_lin, object, anchor));
    let addr = server::serve(bind, hub.clone())?;
    Ok(Console { addr, hub, views: [m, s], _subs: Vec::new(), _z: None })
}
