//! The one error type for a rejected configuration value: it names the key and the problem.

/// A configuration value that was rejected, e.g. `loops.a.kp: must be finite and >= 0, got [-1.0]`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {problem}")]
pub struct Invalid {
    /// The dotted key as a user writes it (`loops.b.admittance_lin`, `channel.to_slave.loss`).
    pub key: String,
    pub problem: String,
}

impl Invalid {
    pub fn new(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self { key: key.into(), problem: problem.into() }
    }

    /// The same error one table further out: `loss` inside `channel.to_slave` becomes
    /// `channel.to_slave.loss`.
    pub fn within(self, table: &str) -> Self {
        Self { key: format!("{table}.{}", self.key), problem: self.problem }
    }
}

/// `Ok` when `v` is finite and `> 0`, else an [`Invalid`] naming `key`.
pub fn positive(key: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be finite and > 0, got {v}")))
    }
}

/// `Ok` when `v` is finite and `>= 0`, else an [`Invalid`] naming `key`.
pub fn non_negative(key: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be finite and >= 0, got {v}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_key() {
        let e = Invalid::new("loss", "must be in [0, 1], got 2").within("channel.to_slave");
        assert_eq!(e.to_string(), "channel.to_slave.loss: must be in [0, 1], got 2");
        assert!(positive("a", 0.0).unwrap_err().to_string().starts_with("a: must be finite and > 0"));
        assert!(non_negative("b", f64::NAN).is_err() && non_negative("b", 0.0).is_ok());
    }
}
