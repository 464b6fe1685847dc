//! A trace's columns as series: a three-column vector series, RMS, percentiles.

use nalgebra::Vector3;
use station::trace::Trace;

/// Columns `{prefix}_x`, `_y`, `_z` as vectors (empty when absent).
pub fn v3(tr: &Trace, prefix: &str) -> Vec<Vector3<f64>> {
    let (x, y, z) = (tr.col(&format!("{prefix}_x")), tr.col(&format!("{prefix}_y")), tr.col(&format!("{prefix}_z")));
    (0..x.len()).map(|i| Vector3::new(x[i], y[i], z[i])).collect()
}

/// [`v3`] when the trace has the columns.
pub fn v3_if(tr: &Trace, prefix: &str) -> Option<Vec<Vector3<f64>>> {
    tr.has(&format!("{prefix}_x")).then(|| v3(tr, prefix))
}

/// Root mean square (0 for none).
pub fn rms(xs: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in xs {
        s += x * x;
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

/// The `p` quantile (0..=1) of `xs` (0 for none).
pub fn percentile(xs: &[f64], p: f64) -> f64 {
    station::percentile(&mut xs.to_vec(), p)
}
