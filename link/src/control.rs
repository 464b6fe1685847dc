//! The link's commands, the same text on its control port and in its schedule:
//! `cut`, `heal`, `freeze`, `thaw`, `set key=value ...` (keys of [`LinkSettings`]), `show`, and `mark` (changes
//! nothing; logged with the bytes each way so far, to measure a window's traffic).
//! A schedule entry is `SECONDS:COMMAND`, in the run's time (`20:cut`, `22:heal`,
//! `30:set delay_ms=50 jitter_ms=5`).

use crate::lane::{BadSetting, LinkSettings};

#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    Cut,
    Heal,
    Freeze,
    Thaw,
    Set(Vec<(String, String)>),
    Show,
    Mark,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BadCommand {
    #[error("link command '{0}': expected cut, heal, freeze, thaw, show, mark or set key=value ...")]
    Unknown(String),
    #[error("link command '{0}': '{1}' is not key=value")]
    NotKeyValue(String, String),
    #[error("link schedule entry '{0}': expected SECONDS:COMMAND with SECONDS >= 0, e.g. 20:cut")]
    Entry(String),
    #[error(transparent)]
    Setting(#[from] BadSetting),
}

impl Command {
    pub fn parse(text: &str) -> Result<Self, BadCommand> {
        let mut words = text.split_whitespace();
        let cmd = match words.next() {
            Some("cut") => Command::Cut,
            Some("heal") => Command::Heal,
            Some("freeze") => Command::Freeze,
            Some("thaw") => Command::Thaw,
            Some("show") => Command::Show,
            Some("mark") => Command::Mark,
            Some("set") => {
                let mut kv = Vec::new();
                for w in words.by_ref() {
                    let (k, v) = w.split_once('=').ok_or_else(|| BadCommand::NotKeyValue(text.into(), w.into()))?;
                    kv.push((k.to_string(), v.to_string()));
                }
                if kv.is_empty() {
                    return Err(BadCommand::Unknown(text.into()));
                }
                // check every key and value now, so that a bad schedule fails at start
                LinkSettings::default().apply(&Command::Set(kv.clone()))?;
                Command::Set(kv)
            }
            _ => return Err(BadCommand::Unknown(text.into())),
        };
        if words.next().is_some() {
            return Err(BadCommand::Unknown(text.into()));
        }
        Ok(cmd)
    }
}

impl LinkSettings {
    /// Apply a command; all of it or (on a bad value) none of it.
    pub fn apply(&mut self, cmd: &Command) -> Result<(), BadSetting> {
        let mut next = *self;
        match cmd {
            Command::Cut => next.cut = true,
            Command::Heal => next.cut = false,
            Command::Freeze => next.frozen = true,
            Command::Thaw => next.frozen = false,
            Command::Show | Command::Mark => {}
            Command::Set(kv) => {
                for (k, v) in kv {
                    next.set(k, v)?;
                }
            }
        }
        *self = next;
        Ok(())
    }
}

/// One timed entry of the schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub at_s: f64,
    pub text: String,
    pub cmd: Command,
}

impl std::str::FromStr for Entry {
    type Err = BadCommand;
    fn from_str(s: &str) -> Result<Self, BadCommand> {
        let (at, text) = s.split_once(':').ok_or_else(|| BadCommand::Entry(s.into()))?;
        let at_s: f64 = at.trim().parse().map_err(|_| BadCommand::Entry(s.into()))?;
        if !(at_s.is_finite() && at_s >= 0.0) {
            return Err(BadCommand::Entry(s.into()));
        }
        Ok(Entry { at_s, text: text.trim().into(), cmd: Command::parse(text)? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_and_entries() {
        assert_eq!(Command::parse("cut").unwrap(), Command::Cut);
        let e: Entry = "22.5:set delay_ms=50 jitter_ms=5".parse().unwrap();
        assert_eq!(e.at_s, 22.5);
        let mut s = LinkSettings::default();
        s.apply(&e.cmd).unwrap();
        assert_eq!((s.delay_ms, s.jitter_ms), (50.0, 5.0));
        s.apply(&Command::Cut).unwrap();
        assert!(s.cut);
        s.apply(&Command::Heal).unwrap();
        assert!(!s.cut);
        s.apply(&"21:freeze".parse::<Entry>().unwrap().cmd).unwrap();
        assert!(s.frozen && !s.cut);
        s.apply(&Command::parse("thaw").unwrap()).unwrap();
        assert!(!s.frozen);
        let before = s;
        let m: Entry = "30:mark".parse().unwrap();
        assert_eq!(m.cmd, Command::Mark);
        s.apply(&m.cmd).unwrap();
        assert_eq!(s, before, "a mark changes no setting");
    }

    #[test]
    fn bad_commands_are_named() {
        assert!(matches!(Command::parse("cutt"), Err(BadCommand::Unknown(_))));
        assert!(matches!(Command::parse("set delay_ms"), Err(BadCommand::NotKeyValue(..))));
        assert!(matches!(Command::parse("set loss=2"), Err(BadCommand::Setting(b)) if b.key == "loss"));
        assert!(matches!("cut".parse::<Entry>(), Err(BadCommand::Entry(_))));
        assert!(matches!("-1:cut".parse::<Entry>(), Err(BadCommand::Entry(_))));
        // all of a set or none of it
        let mut s = LinkSettings::default();
        assert!(s.apply(&Command::Set(vec![("delay_ms".into(), "5".into()), ("loss".into(), "9".into())])).is_err());
        assert_eq!(s.delay_ms, 0.0);
    }
}
