//! The integration tests in virtual time: one binary, no Zenoh linked (setup, analysis and
//! report only; the processes' tests are the `processes` binary).

mod contact;
mod delay;
mod docs;
mod engagement;
mod experiments;
mod features;
mod feed_forward;
mod formulas;
mod limits;
mod modes;
mod observer;
mod options;
pub mod protocol_page;
mod recording;
mod robots;
