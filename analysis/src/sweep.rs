//! A sweep's rows: one per point, its settings, the stability figures and every [`Metrics`]
//! figure (the tables and plots take the columns from [`crate::metrics::FIGURES`]).

use crate::metrics::Metrics;
use crate::summary::Summary;
use serde::{Deserialize, Serialize};
use setup::grid::Point;
use std::path::Path;

/// One row of sweep.csv.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Row {
    pub latency_ms: f64,
    pub jitter_ms: f64,
    pub loss: f64,
    pub seed: u64,
    pub vary: Vec<(String, String)>,
    pub stable: bool,
    pub ports_returned_max_j: f64,
    pub channel_generated_j: f64,
    pub oscillation_max_m: f64,
    pub metrics: Metrics,
    /// What the delay does to the operator (ground truth) and the master's local model.
    #[serde(default)]
    pub delay: crate::delay::DelayFigures,
    /// Contact transparency (ground truth; `None` without an object).
    #[serde(default)]
    pub contact: Option<crate::transparency::ContactFigures>,
    /// Both directions of the pose stream: counts, receive rate, pose age.
    #[serde(default)]
    pub network: crate::summary::Network,
    pub dir: String,
}

impl Row {
    pub fn of(p: &Point, s: &Summary, dir: &Path) -> Self {
        Row {
            latency_ms: p.latency_ms,
            jitter_ms: p.jitter_ms,
            loss: p.loss,
            seed: p.seed,
            vary: p.vary.clone(),
            stable: s.stable,
            ports_returned_max_j: s.stability.energy.ports_returned_max_j,
            channel_generated_j: s.stability.energy.channel_generated_j,
            oscillation_max_m: s.stability.oscillation_max_m,
            metrics: s.metrics.clone(),
            delay: s.delay.clone(),
            contact: s.contact.clone(),
            network: s.network.clone(),
            dir: dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        }
    }
}
