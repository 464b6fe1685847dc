//! The wire format: one byte of protocol version, one byte of message kind, then the message in
//! postcard (varint integers, little-endian IEEE-754 `f64`, length-prefixed sequences). Decoding
//! checks the version, the kind, the size, that no bytes trail, and that every number is finite.

use crate::{ClutchCmd, JointMeasurement, JointSetpoint, PoseMsg, StationStatus};
use serde::de::DeserializeOwned;
use serde::Serialize;

pub const PROTOCOL_VERSION: u8 = 12;
/// Larger payloads are rejected before they are parsed.
pub const MAX_MESSAGE_BYTES: usize = 4096;
/// Joint vectors longer than this are rejected (a serial arm, not a snake).
pub const MAX_JOINTS: usize = 32;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("empty payload")]
    Empty,
    #[error("payload of {0} bytes is over the {MAX_MESSAGE_BYTES}-byte limit")]
    TooLarge(usize),
    #[error("protocol version {got}, this build speaks {PROTOCOL_VERSION}")]
    Version { got: u8 },
    #[error("message kind {got}, expected {expected} ({name})")]
    Kind { got: u8, expected: u8, name: &'static str },
    #[error("malformed {name}: {message}")]
    Malformed { name: &'static str, message: String },
    #[error("{name} has {0} trailing bytes", name = .1)]
    Trailing(usize, &'static str),
    #[error("{name}: field {field} is not finite")]
    NonFinite { name: &'static str, field: &'static str },
    #[error("{name}: {problem}")]
    Invalid { name: &'static str, problem: String },
}

/// How a message type must be carried (docs/protocol.md, *Which stream goes where*).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// A periodic stream where the newest sample wins: a late one is worthless and a lost one
    /// costs nothing. Best effort (unreliable QUIC datagrams where the link offers them): a
    /// retransmission would hold every newer sample behind the lost one.
    Newest,
    /// Every message, in order (commands and status): reliable.
    Every,
}

/// A message the protocol carries: its kind byte, how it is carried and its own checks.
pub trait Message: Serialize + DeserializeOwned {
    const KIND: u8;
    const NAME: &'static str;
    const DELIVERY: Delivery;
    fn check(&self) -> Result<(), DecodeError>;
}

fn finite(name: &'static str, field: &'static str, v: &[f64]) -> Result<(), DecodeError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DecodeError::NonFinite { name, field })
    }
}

fn joints(name: &'static str, field: &'static str, v: &[f64], n: Option<usize>) -> Result<(), DecodeError> {
    if v.is_empty() || v.len() > MAX_JOINTS {
        return Err(DecodeError::Invalid {
            name,
            problem: format!("{field} has {} entries (1..={MAX_JOINTS})", v.len()),
        });
    }
    if let Some(n) = n {
        if v.len() != n {
            return Err(DecodeError::Invalid { name, problem: format!("{field} has {} entries, qr has {n}", v.len()) });
        }
    }
    finite(name, field, v)
}

impl Message for PoseMsg {
    const KIND: u8 = 1;
    const NAME: &'static str = "PoseMsg";
    const DELIVERY: Delivery = Delivery::Newest;
    fn check(&self) -> Result<(), DecodeError> {
        let n = Self::NAME;
        finite(n, "t_send", &[self.t_send])?;
        finite(n, "p", &self.p)?;
        finite(n, "quat", &self.quat)?;
        finite(n, "v", &self.v)?;
        finite(n, "w", &self.w)?;
        finite(n, "energy", &[self.energy])?;
        finite(n, "track_err", &self.track_err)?;
        if let Some(e) = self.echo {
            finite(n, "echo.t", &[e.t])?;
            if !(e.held.is_finite() && e.held >= 0.0) {
                return Err(DecodeError::Invalid { name: n, problem: format!("echo.held {} s, must be >= 0", e.held) });
            }
        }
        for c in self.model.iter().filter(|c| c.kind != crate::ConstraintKind::None) {
            finite(n, "model.n", &c.n)?;
            finite(n, "model.d", &[c.d])?;
            if !(c.k.is_finite() && c.k >= 0.0) {
                return Err(DecodeError::Invalid { name: n, problem: format!("model plane stiffness {} N/m", c.k) });
            }
            let len = c.n.iter().map(|x| x * x).sum::<f64>().sqrt();
            if (len - 1.0).abs() > 1e-6 {
                return Err(DecodeError::Invalid {
                    name: n,
                    problem: format!("model plane normal has length {len}, not a unit vector"),
                });
            }
        }
        let norm = self.quat.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(DecodeError::Invalid {
                name: n,
                problem: format!("quat has norm {norm}, not a unit quaternion"),
            });
        }
        Ok(())
    }
}

impl Message for JointSetpoint {
    const KIND: u8 = 2;
    const NAME: &'static str = "JointSetpoint";
    const DELIVERY: Delivery = Delivery::Newest;
    fn check(&self) -> Result<(), DecodeError> {
        finite(Self::NAME, "t_send", &[self.t_send])?;
        finite(Self::NAME, "t_meas", &[self.t_meas])?;
        joints(Self::NAME, "q", &self.q, None)
    }
}

impl Message for JointMeasurement {
    const KIND: u8 = 3;
    const NAME: &'static str = "JointMeasurement";
    const DELIVERY: Delivery = Delivery::Newest;
    fn check(&self) -> Result<(), DecodeError> {
        finite(Self::NAME, "t", &[self.t])?;
        joints(Self::NAME, "qr", &self.qr, None)?;
        joints(Self::NAME, "qr_dot", &self.qr_dot, Some(self.qr.len()))?;
        joints(Self::NAME, "tau", &self.tau, Some(self.qr.len()))
    }
}

impl Message for StationStatus {
    const KIND: u8 = 4;
    const NAME: &'static str = "StationStatus";
    const DELIVERY: Delivery = Delivery::Every;
    fn check(&self) -> Result<(), DecodeError> {
        finite(Self::NAME, "t", &[self.t])?;
        finite(Self::NAME, "engage_ramp", &[self.engage_ramp])?;
        let t = &self.timing;
        finite(
            Self::NAME,
            "timing",
            &[
                t.period_jitter_us_p50,
                t.period_jitter_us_p99,
                t.period_jitter_us_max,
                t.meas_to_setpoint_us_p50,
                t.meas_to_setpoint_us_p99,
                t.pose_age_us_p50,
                t.pose_age_us_p99,
                t.pose_age_us_max,
            ],
        )
    }
}

impl Message for ClutchCmd {
    const KIND: u8 = 5;
    const NAME: &'static str = "ClutchCmd";
    const DELIVERY: Delivery = Delivery::Every;
    fn check(&self) -> Result<(), DecodeError> {
        Ok(())
    }
}

/// `[version, kind, postcard(msg)]`.
pub fn encode<M: Message>(msg: &M) -> Vec<u8> {
    let mut out = vec![PROTOCOL_VERSION, M::KIND];
    // postcard cannot fail on these types (no maps, no unsized sequences beyond Vec)
    out.extend(postcard::to_allocvec(msg).expect("postcard encodes protocol messages"));
    out
}

/// Decode and check one message of type `M`. Every rejection is a typed error.
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, DecodeError> {
    if bytes.is_empty() {
        return Err(DecodeError::Empty);
    }
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(DecodeError::TooLarge(bytes.len()));
    }
    if bytes[0] != PROTOCOL_VERSION {
        return Err(DecodeError::Version { got: bytes[0] });
    }
    let Some(&kind) = bytes.get(1) else {
        return Err(DecodeError::Malformed { name: M::NAME, message: "no kind byte".into() });
    };
    if kind != M::KIND {
        return Err(DecodeError::Kind { got: kind, expected: M::KIND, name: M::NAME });
    }
    let (msg, rest): (M, &[u8]) = postcard::take_from_bytes(&bytes[2..])
        .map_err(|e| DecodeError::Malformed { name: M::NAME, message: e.to_string() })?;
    if !rest.is_empty() {
        return Err(DecodeError::Trailing(rest.len(), M::NAME));
    }
    msg.check()?;
    Ok(msg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Role;

    fn pose() -> PoseMsg {
        PoseMsg::at_rest(Role::Master, 42, 1.25).with_p([0.1, -0.2, 0.3]).with_v([0.0, 0.01, 0.0]).with_energy(0.75)
    }

    #[test]
    fn round_trips() {
        let p = pose();
        assert_eq!(decode::<PoseMsg>(&encode(&p)).unwrap(), p);
        let m = JointMeasurement { seq: 7, t: 0.5, qr: vec![0.1; 7], qr_dot: vec![0.0; 7], tau: vec![-1.0; 7] };
        assert_eq!(decode::<JointMeasurement>(&encode(&m)).unwrap(), m);
        let s = JointSetpoint { seq: 1, t_send: 0.0, t_meas: 0.0, q: vec![0.2; 7] };
        assert_eq!(decode::<JointSetpoint>(&encode(&s)).unwrap(), s);
    }

    /// The byte layout the README documents.
    #[test]
    fn pose_layout_is_as_documented() {
        let b = encode(&pose());
        assert_eq!(&b[..5], &[PROTOCOL_VERSION, 1, 0, 42, 0]); // version, kind, station=master, seq=42 (varint), t_send...
        assert_eq!(&b[4..12], &1.25f64.to_le_bytes());
        // ..., energy, clutched, holding, track_err, three model planes (kind, n, d), then the
        // echo (an option: 0 for none, or 1 and two f64)
        let tail = 1 + 8 * 3 + 3 * (1 + 8 * 5) + 1;
        assert_eq!(b.len(), 2 + 1 + 1 + 8 * (1 + 3 + 4 + 3 + 3 + 1) + 1 + tail);
        let clutched = b.len() - 1 - tail;
        assert_eq!(&b[clutched - 8..clutched], &pose().energy.to_le_bytes());
        assert_eq!(b[clutched], 0);
        let mut c = pose();
        c.clutched = true;
        assert_eq!(encode(&c)[clutched], 1);
        // a clutched flag that is not 0 or 1 is malformed, not "true"
        let mut bad = encode(&c);
        bad[clutched] = 2;
        assert!(matches!(decode::<PoseMsg>(&bad), Err(DecodeError::Malformed { .. })));
        // with an echo: the option's tag 1, then t and held
        let mut e = pose();
        e.echo = Some(crate::Echo { t: 2.5, held: 0.01 });
        let eb = encode(&e);
        assert_eq!(eb.len(), b.len() + 16);
        assert_eq!(eb[b.len() - 1], 1);
        assert_eq!(&eb[b.len()..b.len() + 8], &2.5f64.to_le_bytes());
        assert_eq!(decode::<PoseMsg>(&eb).unwrap(), e);
        let cmd = ClutchCmd { seq: 3, clutched: true };
        assert_eq!(encode(&cmd), vec![PROTOCOL_VERSION, 5, 3, 1]);
        assert_eq!(decode::<ClutchCmd>(&encode(&cmd)).unwrap(), cmd);
    }

    #[test]
    fn rejections_are_typed() {
        let good = encode(&pose());
        assert_eq!(decode::<PoseMsg>(&[]), Err(DecodeError::Empty));
        assert!(matches!(decode::<PoseMsg>(&good[..good.len() - 3]), Err(DecodeError::Malformed { .. })));
        let mut trailing = good.clone();
        trailing.push(0);
        assert_eq!(decode::<PoseMsg>(&trailing), Err(DecodeError::Trailing(1, "PoseMsg")));
        let mut v = good.clone();
        v[0] = PROTOCOL_VERSION + 1;
        assert_eq!(decode::<PoseMsg>(&v), Err(DecodeError::Version { got: PROTOCOL_VERSION + 1 }));
        assert!(matches!(decode::<JointSetpoint>(&good), Err(DecodeError::Kind { .. })));
        assert!(matches!(decode::<PoseMsg>(&vec![1u8; MAX_MESSAGE_BYTES + 1]), Err(DecodeError::TooLarge(_))));
        let mut nan = pose();
        nan.p[1] = f64::NAN;
        assert_eq!(decode::<PoseMsg>(&encode(&nan)), Err(DecodeError::NonFinite { name: "PoseMsg", field: "p" }));
        let mut plane = pose();
        plane.model[1] =
            crate::Constraint { kind: crate::ConstraintKind::Unilateral, n: [0.0, 2.0, 0.0], d: 0.1, k: 200.0 };
        assert!(decode::<PoseMsg>(&encode(&plane)).unwrap_err().to_string().contains("normal"));
        plane.model[1].n = [0.0, 1.0, 0.0];
        assert_eq!(decode::<PoseMsg>(&encode(&plane)).unwrap(), plane);
        let mut q = pose();
        q.quat = [2.0, 0.0, 0.0, 0.0];
        assert!(matches!(decode::<PoseMsg>(&encode(&q)), Err(DecodeError::Invalid { .. })));
        let m = JointMeasurement { seq: 7, t: 0.5, qr: vec![0.1; 7], qr_dot: vec![0.0; 6], tau: vec![-1.0; 7] };
        assert!(decode::<JointMeasurement>(&encode(&m)).unwrap_err().to_string().contains("qr_dot"));
        let huge = JointSetpoint { seq: 1, t_send: 0.0, t_meas: 0.0, q: vec![0.0; 40] };
        assert!(matches!(decode::<JointSetpoint>(&encode(&huge)), Err(DecodeError::Invalid { .. })));
    }

    /// Arbitrary bytes never panic the decoder.
    #[test]
    fn garbage_never_panics() {
        let mut x: u64 = 0x1234_5678;
        for len in 0..400 {
            let bytes: Vec<u8> = (0..len)
                .map(|i| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    if i == 0 {
                        PROTOCOL_VERSION
                    } else if i == 1 {
                        (x % 6) as u8
                    } else {
                        x as u8
                    }
                })
                .collect();
            let _ = decode::<PoseMsg>(&bytes);
            let _ = decode::<JointMeasurement>(&bytes);
            let _ = decode::<JointSetpoint>(&bytes);
            let _ = decode::<StationStatus>(&bytes);
            let _ = decode::<ClutchCmd>(&bytes);
        }
    }
}
