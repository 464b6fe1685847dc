//! The processes' traces as one, on the master station's time base, joined by column name: at
//! each master row, the newest row at or before its time of each other trace. Columns are
//! prefixed where given (the arms' `hand_x` becomes `m_hand_x`); every other trace's `t` is
//! left out.

use crate::trace::Trace;

/// Index of the last row of `t_col` at or before `t` (rows sorted by `t`), advancing `from`.
fn at_or_before(t_col: &[f64], t: f64, from: &mut usize) -> Option<usize> {
    while *from + 1 < t_col.len() && t_col[*from + 1] <= t {
        *from += 1;
    }
    t_col.first().is_some_and(|t0| *t0 <= t).then_some(*from)
}

/// `base` joined with each `(trace, prefix)`; rows before every trace has one are dropped.
pub fn merge(base: &Trace, others: &[(&Trace, &str)]) -> Trace {
    let mut names = base.names.clone();
    let mut picks: Vec<Vec<usize>> = Vec::new();
    for (tr, prefix) in others {
        let cols: Vec<usize> = (0..tr.names.len()).filter(|i| tr.names[*i] != "t").collect();
        names.extend(cols.iter().map(|i| if prefix.is_empty() { tr.names[*i].clone() } else { format!("{prefix}_{}", tr.names[*i]) }));
        picks.push(cols);
    }
    let times: Vec<Vec<f64>> = others.iter().map(|(tr, _)| if tr.has("t") { tr.col("t") } else { Vec::new() }).collect();
    let mut from = vec![0usize; others.len()];
    let mut out = Trace::new(names);
    'rows: for row in base.rows.iter() {
        let t = row[base.index("t").unwrap_or(0)];
        let mut r = row.clone();
        for (j, (tr, _)) in others.iter().enumerate() {
            let Some(k) = at_or_before(&times[j], t, &mut from[j]) else { continue 'rows };
            r.extend(picks[j].iter().map(|c| tr.rows[k][*c]));
        }
        out.push(r);
    }
    out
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
        let m = merge(&base, &[(&arm, "m")]);
        assert_eq!(m.names, vec!["t", "m_x", "m_hand_x"]);
        // t = 0 has no arm row yet: dropped; t = 1 takes 0.5's; t = 2 and 3 take 2.0's
        assert_eq!(m.col("t"), vec![1.0, 2.0, 3.0]);
        assert_eq!(m.col("m_hand_x"), vec![1.0, 2.0, 2.0]);
    }
}
