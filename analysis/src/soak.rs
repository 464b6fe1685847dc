//! A soak's `[timing]` windows, per process: parsed from the logs, and judged (memory growth).

use serde::{Deserialize, Serialize};

/// One `[timing]` line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowRow {
    pub process: String,
    pub t: f64,
    pub cycles: f64,
    pub step_us_p50: f64,
    pub step_us_p99: f64,
    pub jitter_us_p50: f64,
    pub jitter_us_p99: f64,
    pub jitter_us_max: f64,
    pub overruns: f64,
    pub rss_kb: f64,
}

/// Parse a `[timing] NAME k=v ...` line (`None` for any other line).
pub fn parse_line(line: &str) -> Option<WindowRow> {
    let rest = line.trim().strip_prefix("[timing] ")?;
    let mut it = rest.split_whitespace();
    let process = it.next()?.to_string();
    let kv: std::collections::HashMap<&str, f64> =
        it.filter_map(|p| p.split_once('=')).filter_map(|(k, v)| Some((k, v.parse().ok()?))).collect();
    let g = |k: &str| kv.get(k).copied();
    Some(WindowRow {
        process,
        t: g("t")?,
        cycles: g("cycles")?,
        step_us_p50: g("step_us_p50")?,
        step_us_p99: g("step_us_p99")?,
        jitter_us_p50: g("jitter_us_p50")?,
        jitter_us_p99: g("jitter_us_p99")?,
        jitter_us_max: g("jitter_us_max")?,
        overruns: g("overruns")?,
        rss_kb: g("rss_kb")?,
    })
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ProcessSoak {
    pub process: String,
    pub windows: usize,
    pub rss_kb_second: f64,
    pub rss_kb_last: f64,
    pub rss_growth_kb: f64,
    pub step_us_p50_first: f64,
    pub step_us_p50_last: f64,
    pub jitter_us_p99_first: f64,
    pub jitter_us_p99_last: f64,
    pub grew: bool,
}

/// Per process: memory from the second window (after warm-up) to the last, timing first to last.
pub fn assess(rows: &[WindowRow], max_pct: f64, max_kb: f64) -> Vec<ProcessSoak> {
    let mut names: Vec<&str> = rows.iter().map(|r| r.process.as_str()).collect();
    names.sort();
    names.dedup();
    names
        .into_iter()
        .map(|n| {
            let w: Vec<&WindowRow> = rows.iter().filter(|r| r.process == n).collect();
            let (first, last) = (w[0], w[w.len() - 1]);
            let second = w.get(1).copied().unwrap_or(first);
            let growth = last.rss_kb - second.rss_kb;
            let allowed = (second.rss_kb * max_pct / 100.0).max(max_kb);
            ProcessSoak {
                process: n.to_string(),
                windows: w.len(),
                rss_kb_second: second.rss_kb,
                rss_kb_last: last.rss_kb,
                rss_growth_kb: growth,
                step_us_p50_first: first.step_us_p50,
                step_us_p50_last: last.step_us_p50,
                jitter_us_p99_first: first.jitter_us_p99,
                jitter_us_p99_last: last.jitter_us_p99,
                grew: growth > allowed,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_timing_lines_and_flags_growth() {
        let l = "[timing] master t=61.0 window_s=60.0 cycles=60000 step_us_p50=20.5 step_us_p99=60.0 jitter_us_p50=70.5 jitter_us_p99=900.0 jitter_us_max=2000.0 overruns=3 rss_kb=12000";
        let r = parse_line(l).unwrap();
        assert_eq!((r.process.as_str(), r.cycles, r.rss_kb), ("master", 60000.0, 12000.0));
        assert!(parse_line("[timing] master t=x").is_none() && parse_line("other").is_none());
        let mk = |t: f64, rss: f64| WindowRow { t, rss_kb: rss, ..r.clone() };
        let flat = assess(&[mk(60.0, 20000.0), mk(120.0, 12000.0), mk(180.0, 12100.0)], 10.0, 2048.0);
        assert!(!flat[0].grew, "the first window (warm-up) is not the reference; 100 kB is within bounds");
        let grew = assess(&[mk(60.0, 12000.0), mk(120.0, 12000.0), mk(180.0, 16000.0)], 10.0, 2048.0);
        assert!(grew[0].grew && grew[0].rss_growth_kb == 4000.0);
    }
}
