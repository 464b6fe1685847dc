//! What observers of a run (the ROS 2 bridge, a console) take beside the control traffic; no
//! loop reads these. A station's force estimate ([`StationTelemetry`]), and, in simulation
//! only, the arm simulator's ground truth of the forces on the tool ([`ArmTruth`]); and what an
//! operator console sends a simulated arm: its hand's target ([`HandTarget`]), and the stations their injected channel ([`ChannelCmd`]) and their passivity scheme ([`PassivityCmd`]).

use crate::codec::Delivery;
use crate::codec::{DecodeError, Message};
use crate::Role;
use serde::{Deserialize, Serialize};

/// A station's estimate of the external wrench at its arm's real tool, each step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StationTelemetry {
    pub station: Role,
    pub seq: u64,
    /// The stamp of the measurement it was estimated from (the run's clock, s).
    pub t: f64,
    /// Force (N) and torque about the tool point (N·m), in the arm's base frame: the momentum
    /// observer's where the station runs it (`observer`), else the joint controller's
    /// quasi-static wrench (the real-to-simulated spring, `Ko J(qr) (qr - q)`).
    pub wrench: [f64; 6],
    pub observer: bool,
    /// The age of the peer pose loop a followed in this step, from its publication (s; the
    /// injected channel's delay included); -1 when loop a followed none.
    pub pose_age_s: f64,
}

/// The arm simulator's wrenches on the tool (force N, torque N·m about the tool point, in the
/// arm's base frame), at each joint-interface sample: the hand's and the object's. A real arm
/// has no such message; it is the ground truth the estimates are measured against.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmTruth {
    pub seq: u64,
    pub t: f64,
    pub hand: [f64; 6],
    pub contact: [f64; 6],
}

/// An operator's hand target for an arm whose hand is live (`sim-arm`'s `HandMotion::Live`): the
/// offset from where the hand grasped the arm, in the arm's base frame, m. From a console.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandTarget {
    pub seq: u64,
    pub offset: [f64; 3],
}

impl Message for HandTarget {
    const KIND: u8 = 8;
    const NAME: &'static str = "HandTarget";
    const DELIVERY: Delivery = Delivery::Every;
    fn check(&self) -> Result<(), DecodeError> {
        finite(Self::NAME, "offset", &self.offset)?;
        if self.offset.iter().any(|x| x.abs() > 1.0) {
            return Err(DecodeError::Invalid {
                name: Self::NAME,
                problem: format!("offset {:?} m is beyond 1 m", self.offset),
            });
        }
        Ok(())
    }
}

/// An operator's setting of the injected channel on both stations' incoming poses (the
/// console's sliders): one-way latency and jitter (ms) and loss probability, applied from the
/// next pose on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChannelCmd {
    pub seq: u64,
    pub latency_ms: f64,
    pub jitter_ms: f64,
    pub loss: f64,
}

impl Message for ChannelCmd {
    const KIND: u8 = 9;
    const NAME: &'static str = "ChannelCmd";
    const DELIVERY: Delivery = Delivery::Every;
    fn check(&self) -> Result<(), DecodeError> {
        finite(Self::NAME, "latency_ms", &[self.latency_ms, self.jitter_ms, self.loss])?;
        let bad = |problem: String| Err(DecodeError::Invalid { name: Self::NAME, problem });
        if !(0.0..=2000.0).contains(&self.latency_ms) {
            return bad(format!("latency_ms {} is outside 0..=2000", self.latency_ms));
        }
        if !(0.0..=1000.0).contains(&self.jitter_ms) {
            return bad(format!("jitter_ms {} is outside 0..=1000", self.jitter_ms));
        }
        if !(0.0..=1.0).contains(&self.loss) {
            return bad(format!("loss {} is outside 0..=1", self.loss));
        }
        Ok(())
    }
}

/// The passivity scheme (`teleop.passivity`; docs/delay-and-passivity.md): the one type
/// for the configuration, the stations, their status and the console's command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PassivityScheme {
    /// Observe only.
    #[default]
    Off,
    /// Keep each station passive at its ports (loop b's feed-forward fades while the station's
    /// observed energy is negative); the channel is observed only.
    Tdpa,
    /// As `tdpa`, and keep the channel passive too (loop a's target shaped).
    TdpaChannel,
}

impl PassivityScheme {
    /// The station-port controller acts.
    pub fn stations(self) -> bool {
        self != PassivityScheme::Off
    }

    /// The channel controller acts.
    pub fn channel(self) -> bool {
        self == PassivityScheme::TdpaChannel
    }

    /// The trace's number for it (`pc_scheme`): 0 off, 1 tdpa, 2 tdpa_channel.
    pub fn index(self) -> u8 {
        self as u8
    }
}

/// An operator's choice of the passivity scheme on both stations (the console's list), applied
/// from their next step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PassivityCmd {
    pub seq: u64,
    pub scheme: PassivityScheme,
}

impl Message for PassivityCmd {
    const KIND: u8 = 10;
    const NAME: &'static str = "PassivityCmd";
    const DELIVERY: Delivery = Delivery::Every;
    fn check(&self) -> Result<(), DecodeError> {
        Ok(())
    }
}

fn finite(name: &'static str, field: &'static str, v: &[f64]) -> Result<(), DecodeError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DecodeError::NonFinite { name, field })
    }
}

impl Message for StationTelemetry {
    const KIND: u8 = 6;
    const NAME: &'static str = "StationTelemetry";
    const DELIVERY: Delivery = Delivery::Newest;
    fn check(&self) -> Result<(), DecodeError> {
        finite(Self::NAME, "t", &[self.t])?;
        finite(Self::NAME, "wrench", &self.wrench)?;
        finite(Self::NAME, "pose_age_s", &[self.pose_age_s])
    }
}

impl Message for ArmTruth {
    const KIND: u8 = 7;
    const NAME: &'static str = "ArmTruth";
    const DELIVERY: Delivery = Delivery::Newest;
    fn check(&self) -> Result<(), DecodeError> {
        finite(Self::NAME, "t", &[self.t])?;
        finite(Self::NAME, "hand", &self.hand)?;
        finite(Self::NAME, "contact", &self.contact)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{decode, encode};

    #[test]
    fn round_trip_and_refuse_non_finite() {
        let t = StationTelemetry {
            station: Role::Slave,
            seq: 3,
            t: 1.5,
            wrench: [1.0, -2.0, 0.5, 0.0, 0.0, 0.1],
            observer: true,
            pose_age_s: 0.012,
        };
        assert_eq!(decode::<StationTelemetry>(&encode(&t)), Ok(t));
        let mut bad = t;
        bad.wrench[2] = f64::NAN;
        assert!(matches!(
            decode::<StationTelemetry>(&encode(&bad)),
            Err(DecodeError::NonFinite { field: "wrench", .. })
        ));
        let a = ArmTruth { seq: 9, t: 0.01, hand: [0.0; 6], contact: [-3.0, 0.0, 0.0, 0.0, 0.0, 0.0] };
        assert_eq!(decode::<ArmTruth>(&encode(&a)), Ok(a));
        assert!(matches!(decode::<ArmTruth>(&encode(&t)), Err(DecodeError::Kind { got: 6, expected: 7, .. })));
        let h = HandTarget { seq: 1, offset: [0.05, 0.0, 0.0] };
        assert_eq!(decode::<HandTarget>(&encode(&h)), Ok(h));
        let c = ChannelCmd { seq: 1, latency_ms: 200.0, jitter_ms: 20.0, loss: 0.0 };
        assert_eq!(decode::<ChannelCmd>(&encode(&c)), Ok(c));
        let e = decode::<ChannelCmd>(&encode(&ChannelCmd { loss: 1.5, ..c })).unwrap_err();
        assert!(e.to_string().contains("loss 1.5"), "{e}");
        let far = HandTarget { seq: 2, offset: [2.0, 0.0, 0.0] };
        assert!(matches!(decode::<HandTarget>(&encode(&far)), Err(DecodeError::Invalid { .. })));
        for mode in [PassivityScheme::Off, PassivityScheme::Tdpa, PassivityScheme::TdpaChannel] {
            let p = PassivityCmd { seq: 4, scheme: mode };
            let b = encode(&p);
            assert_eq!(decode::<PassivityCmd>(&b), Ok(p));
            // version, kind, seq, then the mode's index
            assert_eq!(b[2..], [4, mode.index()]);
        }
        // a mode past the last is refused by the decoder, not taken as another
        let e = decode::<PassivityCmd>(&[crate::PROTOCOL_VERSION, 10, 4, 3]).unwrap_err();
        assert!(matches!(e, DecodeError::Malformed { .. }), "{e}");
    }
}
