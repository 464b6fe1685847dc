//! Time-domain passivity (TDPA: passivity observers and controllers) for a delayed channel.
//! Pure; time is an input. Two observers run at each station, always (the trace's `pc_*`
//! columns); `teleop.passivity` chooses which controllers act.
//!
//! **The station's ports** ([`StationPort`], `tdpa`). A station with its arm exchanges energy at
//! the coupling (loop a) and at the physical port (the operator's hand, or the object). Loop b's
//! feed-forward of the real tool's twist (`t_u`, eq. 16) makes it *active* below its arm's
//! resonance (README, delay findings): that, not the channel, is what a delay turns into an
//! oscillation. The controller fades the feed-forward while the station's observed energy is
//! negative.
//!
//! **The channel** (`Tdpa` below; it acts with `tdpa_channel`). Each station's loop a pulls its
//! simulated tool toward the peer's pose carried to now plus its fed-forward twist, `p + lead v`:
//! a spring of stiffness `Ke = Kp,a w_a² / (𝒦p w_b²)` (eq. 20) storing `H = ½ Σ Ke (x_t − x)²`.
//! The springs are the stations'; the network is the two delay lines. At station i, over one
//! step, two ends of it do work:
//! - the input end of i → j: i's own motion changes `H` by `ΔH_own` (> 0: i stretched its spring,
//!   energy *into* the network; < 0: the spring gave energy back to i, *out* of it);
//! - the output end of j → i: the target's motion changes `H` by `ΔH_tgt` (> 0: the channel
//!   stretched i's spring, energy *out*; < 0: energy back *in*).
//!
//! Station i sums what it put in (`sent`) and what it got (`received`) and sends `sent` with its
//! pose (`PoseMsg::energy`), so it arrives with the channel's delay. The network stays passive if
//! every station keeps `received(t) ≤ sent_peer(t − T)` (the sum over both stations of
//! `sent − received` is then at least `sent(t) − sent(t − T) ≥ 0`). The target end is admittance
//! type (it gives the station a position), so the controller shapes the target's motion: each
//! step it lets the target stretch the spring by at most the observed margin; first it drops the
//! drift compensation, then it scales the step down, and with a deficit it moves the target
//! toward `x`, burning stored energy. Scaling the target's steps leaves a *drift*
//! `x_peer − x_t`; the compensation pulls it back at `1/drift_tau_s`, but only with energy the
//! margin has. Both margins are capped (`reservoir_j`): energy a long smooth motion banks cannot
//! pay for a later oscillation. Translation only: the rotational coupling is not observed.

mod station_port;
pub use station_port::StationPort;

use crate::config::TeleopSettings;
use crate::supervise::PeerTarget;
use nalgebra::Vector3;

/// The mode (`teleop.passivity`): off, `tdpa` (the station ports, [`StationPort`]: loop b's
/// feed-forward fades while the station's observed energy is negative) or `tdpa_channel` (and
/// loop a's target shaped, see above). The wire's type, so that a console can set it live
/// (`protocol::PassivityCmd`).
pub use protocol::PassivityScheme as Scheme;

/// Loop a as a spring: its stiffness per translational axis (N/m) and the lead of its fed-forward
/// twist (s): loop a pulls the simulated tool toward `p + lead · v` as a spring of stiffness `ke`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    pub ke: Vector3<f64>,
    pub lead: Vector3<f64>,
}

impl Coupling {
    pub fn of(loops: &crate::config::Loops) -> Self {
        Self { ke: loops.coupling_stiffness(), lead: loops.coupling_lead() }
    }

    /// The spring's energy at a stretch `d` (target − tool), J.
    pub fn energy(&self, d: &Vector3<f64>) -> f64 {
        0.5 * d.component_mul(d).dot(&self.ke)
    }
}

/// The observer's and controller's state at one station.
#[derive(Debug, Clone)]
pub struct Tdpa {
    cfg: TeleopSettings,
    coupling: Coupling,
    /// The (shaped) target, the peer's last raw position, and this station's tool at the last
    /// step, all in the teleoperation frame.
    target: Option<Vector3<f64>>,
    peer_prev: Option<Vector3<f64>>,
    own: Option<Vector3<f64>>,
    /// The margin the controller may spend (≤ sent_peer − received + dissipated, ≤ reservoir).
    margin: f64,
    pub sent: f64,
    pub received: f64,
    /// The peer's `sent`, as the newest pose brought it.
    pub peer_sent: f64,
    pub dissipated: f64,
    /// Energy the spring got when the peer appeared (no one sent it: the engagement cap bounds it).
    pub engagement: f64,
    /// This step's scale on the target's motion (1: untouched).
    pub alpha: f64,
    /// The work loop a's spring did on this station's simulated tool over its last step, J.
    pub own_work: f64,
}

impl Tdpa {
    /// The scheme it runs.
    pub fn scheme(&self) -> Scheme {
        self.cfg.passivity
    }

    /// Switch the scheme from the next step on (a console's command); the observers run on.
    pub fn set_scheme(&mut self, scheme: Scheme) {
        self.cfg.passivity = scheme;
    }

    pub fn new(cfg: TeleopSettings, coupling: Coupling) -> Self {
        Self {
            cfg,
            coupling,
            target: None,
            peer_prev: None,
            own: None,
            margin: 0.0,
            sent: 0.0,
            received: 0.0,
            peer_sent: 0.0,
            dissipated: 0.0,
            engagement: 0.0,
            alpha: 1.0,
            own_work: 0.0,
        }
    }

    fn h(&self, target: &Vector3<f64>, x: &Vector3<f64>) -> f64 {
        self.coupling.energy(&(target - x))
    }

    /// The target's distance from the peer's pose, m.
    pub fn drift(&self) -> f64 {
        match (self.target, self.peer_prev) {
            (Some(t), Some(p)) => (p - t).norm(),
            _ => 0.0,
        }
    }

    /// The observed margin of this side: what the peer sent minus what this side received, plus
    /// what the controller burnt (< 0: the network generated energy here).
    pub fn observed(&self) -> f64 {
        self.peer_sent - self.received + self.dissipated
    }

    fn gave(&mut self, dh_in: f64) {
        if dh_in >= 0.0 {
            self.sent += dh_in;
        } else {
            self.received -= dh_in;
            self.margin += dh_in;
        }
    }

    /// Shape loop a's target for this step of `dt`. `x` is the simulated tool now (teleoperation
    /// frame), `peer` the link's target (`None`: the peer is gone, the spring is released).
    pub fn filter(&mut self, peer: Option<PeerTarget>, x: Vector3<f64>, dt: f64) -> Option<PeerTarget> {
        self.alpha = 1.0;
        // the work this station's own last step did on its spring
        self.own_work = 0.0;
        if let (Some(t), Some(own)) = (self.target, self.own) {
            let dh = self.h(&t, &x) - self.h(&t, &own);
            self.own_work = -dh;
            self.gave(dh);
        }
        self.own = Some(x);
        let Some(peer) = peer else {
            self.target = None;
            self.peer_prev = None;
            return None;
        };
        // loop a's effective target: the peer's pose plus its fed-forward twist, `Kp,a (p − x) +
        // ff v = Kp,a (p + lead v − x)`; the observer accounts for all of loop a's pull
        let p = Vector3::from(peer.msg.p) + Vector3::from(peer.msg.v).component_mul(&self.coupling.lead);
        let grown = (peer.msg.energy - self.peer_sent).max(0.0);
        self.peer_sent = self.peer_sent.max(peer.msg.energy);
        self.margin = (self.margin + grown).min(self.cfg.reservoir_j);
        let (Some(t0), Some(p0)) = (self.target, self.peer_prev) else {
            // engagement: the spring starts at the peer's pose
            self.engagement += self.h(&p, &x);
            self.target = Some(p);
            self.peer_prev = Some(p);
            return Some(self.apply(peer, p));
        };
        self.peer_prev = Some(p);
        let h0 = self.h(&t0, &x);
        let mut target = match self.cfg.passivity {
            Scheme::Off | Scheme::Tdpa => p,
            Scheme::TdpaChannel => self.shape(t0, p - p0, (p0 - t0) * (dt / self.cfg.drift_tau_s).min(1.0), x, h0),
        };
        self.gave(h0 - self.h(&target, &x));
        if self.cfg.passivity.channel() && self.margin < 0.0 {
            // a deficit (the spring gave this side more than it was sent): burn stored energy
            let h = self.h(&target, &x);
            if h > 0.0 {
                let burn = (-self.margin).min(h);
                target = x + (target - x) * (1.0 - burn / h).max(0.0).sqrt();
                self.dissipated += burn;
                self.margin += burn;
                self.alpha = 0.0;
            }
        }
        self.target = Some(target);
        Some(self.apply(peer, target))
    }

    /// Loop a's target with the effective `target` (the passivity layer's, or the peer's pose
    /// untouched while it only observes).
    fn apply(&self, mut peer: PeerTarget, target: Vector3<f64>) -> PeerTarget {
        if self.cfg.passivity.channel() {
            // the fed-forward twist is inside the effective target now
            peer.msg.p = target.into();
            peer.msg.v = [0.0; 3];
        }
        peer
    }

    /// The target's next position from `t0`: the peer's `step` plus the drift compensation
    /// `comp`, as far as the margin pays for the energy it puts into the spring (compensation
    /// dropped first, then the step scaled).
    fn shape(
        &mut self,
        t0: Vector3<f64>,
        step: Vector3<f64>,
        comp: Vector3<f64>,
        x: Vector3<f64>,
        h0: f64,
    ) -> Vector3<f64> {
        let budget = self.margin.max(0.0);
        let fits = |c: Vector3<f64>| self.h(&c, &x) - h0 <= budget;
        let with = t0 + step;
        if fits(with + comp) {
            with + comp
        } else if fits(with) {
            with + comp * largest(|s| fits(with + comp * s))
        } else {
            let a = largest(|a| fits(t0 + step * a));
            self.alpha = a;
            t0 + step * a
        }
    }
}

/// The largest `s` in [0, 1] with `ok(s)`, given `ok(0)` (bisection; `ok` holds on an interval
/// from 0, as a convex energy below a budget does).
pub(crate) fn largest(ok: impl Fn(f64) -> bool) -> f64 {
    if ok(1.0) {
        return 1.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests;
