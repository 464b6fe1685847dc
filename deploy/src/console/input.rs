//! What a console page may send, read and checked (pure): a hand target, the clutch, the
//! injected channel, the passivity scheme, a recording's start and stop, a reset, a ping. Every refusal names what was wrong; a target outside the
//! workspace is clamped, and the clamp said.

use serde_json::Value;

/// How far the hand target may go from where the hand took the arm, per axis, m (the arm
/// simulator clamps to the same reach: `sim_arm::world::LIVE_REACH_M`).
pub const REACH_M: f64 = sim_arm::world::LIVE_REACH_M;

#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    /// The hand target, teleoperation frame, m from where the hand took the arm; whether it
    /// was clamped to [`REACH_M`].
    Target {
        p: [f64; 3],
        clamped: bool,
    },
    Clutch {
        on: bool,
    },
    Channel {
        latency_ms: f64,
        jitter_ms: f64,
        loss: f64,
    },
    /// The passivity scheme on both stations.
    Passivity {
        scheme: protocol::PassivityScheme,
    },
    /// Start or stop a recording (its folder is written when the run ends).
    Record {
        on: bool,
    },
    /// The target back to where the hand took the arm.
    Reset,
    Ping {
        id: u64,
    },
}

fn number(v: &Value, key: &str, lo: f64, hi: f64) -> Result<f64, String> {
    let x = v[key].as_f64().ok_or_else(|| format!("'{key}' must be a number"))?;
    if !(lo..=hi).contains(&x) {
        return Err(format!("'{key}' {x} is outside {lo}..={hi}"));
    }
    Ok(x)
}

/// Read one message from the page.
pub fn parse(text: &str) -> Result<Input, String> {
    if text.len() > 4096 {
        return Err(format!("a message of {} bytes (at most 4096)", text.len()));
    }
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    match v["op"].as_str() {
        Some("target") => {
            let a = v["p"].as_array().filter(|a| a.len() == 3).ok_or("'p' must be [x, y, z] in m")?;
            let mut p = [0.0; 3];
            let mut clamped = false;
            for (k, x) in a.iter().enumerate() {
                let x = x.as_f64().filter(|x| x.is_finite()).ok_or("'p' must hold three finite numbers")?;
                let c = x.clamp(-REACH_M, REACH_M);
                clamped |= c != x;
                p[k] = c;
            }
            Ok(Input::Target { p, clamped })
        }
        Some("clutch") => Ok(Input::Clutch { on: v["on"].as_bool().ok_or("'on' must be true or false")? }),
        Some("channel") => Ok(Input::Channel {
            latency_ms: number(&v, "latency_ms", 0.0, 2000.0)?,
            jitter_ms: number(&v, "jitter_ms", 0.0, 1000.0)?,
            loss: number(&v, "loss", 0.0, 1.0)?,
        }),
        Some("passivity") => {
            let m = v["scheme"].as_str().ok_or("'scheme' must be off, tdpa or tdpa_channel")?;
            let scheme = serde_json::from_value(Value::String(m.into()))
                .map_err(|_| format!("'scheme' {m} is not one of off, tdpa, tdpa_channel"))?;
            Ok(Input::Passivity { scheme })
        }
        Some("record") => Ok(Input::Record { on: v["on"].as_bool().ok_or("'on' must be true or false")? }),
        Some("reset") => Ok(Input::Reset),
        Some("ping") => Ok(Input::Ping { id: v["id"].as_u64().ok_or("'id' must be a whole number")? }),
        Some(op) => Err(format!("op '{op}' is not one of target, clutch, channel, passivity, record, reset, ping")),
        None => Err("a message without 'op'".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_are_read_and_bad_ones_named() {
        assert_eq!(
            parse(r#"{"op":"target","p":[0.05,0,0]}"#),
            Ok(Input::Target { p: [0.05, 0.0, 0.0], clamped: false })
        );
        assert_eq!(
            parse(r#"{"op":"target","p":[3,0,-1]}"#),
            Ok(Input::Target { p: [REACH_M, 0.0, -REACH_M], clamped: true }),
            "outside the workspace: clamped and said"
        );
        assert_eq!(parse(r#"{"op":"clutch","on":true}"#), Ok(Input::Clutch { on: true }));
        assert_eq!(
            parse(r#"{"op":"channel","latency_ms":200,"jitter_ms":0,"loss":0}"#),
            Ok(Input::Channel { latency_ms: 200.0, jitter_ms: 0.0, loss: 0.0 })
        );
        assert_eq!(
            parse(r#"{"op":"passivity","scheme":"tdpa_channel"}"#),
            Ok(Input::Passivity { scheme: protocol::PassivityScheme::TdpaChannel })
        );
        for (bad, says) in [
            ("{nope", "not JSON"),
            (r#"{"op":"target","p":[0,0]}"#, "'p'"),
            (r#"{"op":"target","p":[0,"x",0]}"#, "finite"),
            (r#"{"op":"clutch"}"#, "'on'"),
            (r#"{"op":"channel","latency_ms":-5,"jitter_ms":0,"loss":0}"#, "'latency_ms' -5"),
            (r#"{"op":"channel","latency_ms":5,"jitter_ms":0,"loss":2}"#, "'loss' 2"),
            (r#"{"op":"passivity"}"#, "'scheme' must be"),
            (r#"{"op":"passivity","scheme":"max"}"#, "'scheme' max is not one of"),
            (r#"{"op":"record","on":1}"#, "'on' must be"),
            (r#"{"op":"fly"}"#, "op 'fly'"),
            (r#"{"x":1}"#, "without 'op'"),
        ] {
            let e = parse(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
        assert!(parse(&"x".repeat(5000)).unwrap_err().contains("5000 bytes"));
    }
}
