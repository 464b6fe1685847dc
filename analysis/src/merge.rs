//! The processes' traces as one, on the master station's time base, joined by column name: at
//! each master row, the newest row at or before its time of each other trace. Columns are
//! prefixed where given (the arms' `hand_x` becomes `m_hand_x`); every other trace's `t` is
//! left out.

use station::trace::Trace;

/// Index of the last row of `t_col` at or before `t` (rows sorted by `t`), advancing `from`.
fn at_or_before(t_col: &[f64], t: f64, from: &mut usize) -> Option<usize> {
    while *from + 1 < t_col.len() && t_col[*from + 1] <= t {
        *from += 1;
    }
    t_col.first().is_some_and(|t0| *t0 <= t).then_some(*from)
}

/// Each `(trace, prefix)` sampled at `times`: a row per time at which every trace has a row at
/// or before it (a trace that ended, like a killed station's, keeps its last row). Columns: `t`,
/// then each trace's own (but its `t`), prefixed where a prefix is given.
pub fn merge(times: &[f64], traces: &[(&Trace, &str)]) -> Trace {
    let mut names = vec!["t".to_string()];
    let mut picks: Vec<Vec<usize>> = Vec::new();
    for (tr, prefix) in traces {
        let cols: Vec<usize> = (0..tr.names.len()).filter(|i| tr.names[*i] != "t").collect();
        names.extend(cols.iter().map(|i| {
            if prefix.is_empty() {
                tr.names[*i].clone()
            } else {
                format!("{prefix}_{}", tr.names[*i])
            }
        }));
        picks.push(cols);
    }
    let cols: Vec<Vec<f64>> = traces.iter().map(|(tr, _)| if tr.has("t") { tr.col("t") } else { Vec::new() }).collect();
    let mut from = vec![0usize; traces.len()];
    let mut out = Trace::new(names);
    'rows: for t in times {
        let mut r = vec![*t];
        for (j, (tr, _)) in traces.iter().enumerate() {
            let Some(k) = at_or_before(&cols[j], *t, &mut from[j]) else { continue 'rows };
            r.extend(picks[j].iter().map(|c| tr.rows[k][*c]));
        }
        out.push(r);
    }
    out
}

/// The time base of a merge: the master station's rows, then the slave's after the master's
/// last (a master that died leaves the slave's time to go on).
pub fn time_base(master: &Trace, slave: Option<&Trace>) -> Vec<f64> {
    let mut t = if master.has("t") { master.col("t") } else { Vec::new() };
    let last = t.last().copied().unwrap_or(f64::NEG_INFINITY);
    if let Some(s) = slave.filter(|s| s.has("t")) {
        t.extend(s.col("t").into_iter().filter(|v| *v > last));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joins_by_name_at_or_before() {
        let mut base = Trace::new(vec!["t".into(), "m_x".into()]);
        for k in 0..4 {
            base.push(vec![k as f64, 10.0 + k as f64]);
        }
        let mut arm = Trace::new(vec!["t".into(), "hand_x".into()]);
        arm.push(vec![0.5, 1.0]);
        arm.push(vec![2.0, 2.0]);
        let m = merge(&time_base(&base, None), &[(&base, ""), (&arm, "m")]);
        assert_eq!(m.names, vec!["t", "m_x", "m_hand_x"]);
        // t = 0 has no arm row yet: dropped; t = 1 takes 0.5's; t = 2 and 3 take 2.0's
        assert_eq!(m.col("t"), vec![1.0, 2.0, 3.0]);
        assert_eq!(m.col("m_hand_x"), vec![1.0, 2.0, 2.0]);
        // the slave's time goes on after the master's last row, which then stands
        let mut slave = Trace::new(vec!["t".into(), "s_x".into()]);
        for k in 0..6 {
            slave.push(vec![k as f64 + 0.5, k as f64]);
        }
        let times = time_base(&base, Some(&slave));
        assert_eq!(times, vec![0.0, 1.0, 2.0, 3.0, 3.5, 4.5, 5.5]);
        let m = merge(&times, &[(&base, ""), (&slave, "")]);
        assert_eq!(m.col("m_x"), vec![11.0, 12.0, 13.0, 13.0, 13.0, 13.0]);
    }
}
