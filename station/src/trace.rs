//! A run's time series: named columns of f64, one row per controller cycle, written as CSV.

use std::io::Write;

#[derive(Debug, Clone, Default)]
pub struct Trace {
    pub names: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Trace {
    pub fn new(names: Vec<String>) -> Self {
        Self { names, rows: Vec::new() }
    }

    pub fn push(&mut self, row: Vec<f64>) {
        debug_assert_eq!(row.len(), self.names.len());
        self.rows.push(row);
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A column by name; a missing name is a programming error named in the panic.
    pub fn col(&self, name: &str) -> Vec<f64> {
        let i = self.index(name).unwrap_or_else(|| panic!("trace has no column '{name}'"));
        self.rows.iter().map(|r| r[i]).collect()
    }

    pub fn has(&self, name: &str) -> bool {
        self.index(name).is_some()
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    pub fn write_csv(&self, path: &std::path::Path) -> std::io::Result<()> {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(f, "{}", self.names.join(","))?;
        for r in &self.rows {
            for (i, v) in r.iter().enumerate() {
                if i > 0 {
                    f.write_all(b",")?;
                }
                write!(f, "{v:.9}")?;
            }
            f.write_all(b"\n")?;
        }
        f.flush()
    }
}

/// Builds one row by name, so that the harness cannot put a value in the wrong column. Names
/// are only built for the first row (`naming`); later rows must put the same columns in order.
pub struct RowBuilder {
    naming: bool,
    pub names: Vec<String>,
    pub values: Vec<f64>,
}

impl RowBuilder {
    pub fn new(naming: bool) -> Self {
        Self { naming, names: Vec::new(), values: Vec::with_capacity(128) }
    }

    /// Start another row, in `values` if given (a buffer handed back, so no allocation).
    pub fn reset(&mut self, naming: bool, values: Option<Vec<f64>>) {
        self.naming = naming;
        self.names.clear();
        if let Some(v) = values {
            self.values = v;
        }
        self.values.clear();
    }

    /// The row's values, leaving an empty buffer behind.
    pub fn take_values(&mut self) -> Vec<f64> {
        std::mem::take(&mut self.values)
    }

    /// Column `{prefix}_{name}` (or just `name` with an empty prefix).
    pub fn put(&mut self, prefix: &str, name: &str, v: f64) -> &mut Self {
        if self.naming {
            self.names.push(if prefix.is_empty() { name.to_string() } else { format!("{prefix}_{name}") });
        }
        self.values.push(v);
        self
    }

    /// Columns `{prefix}_{name}_0`, `_1`, ... (one per joint; names built only when naming).
    pub fn put_joints(&mut self, prefix: &str, name: &str, v: &[f64]) -> &mut Self {
        for (i, x) in v.iter().enumerate() {
            if self.naming {
                self.names.push(format!("{prefix}_{name}_{i}"));
            }
            self.values.push(*x);
        }
        self
    }

    /// Columns `{prefix}_{name}_qw`, `_qx`, `_qy`, `_qz`: a rotation as a unit quaternion.
    pub fn put_quat(&mut self, prefix: &str, name: &str, r: &nalgebra::Rotation3<f64>) -> &mut Self {
        let q = nalgebra::UnitQuaternion::from_rotation_matrix(r);
        for (axis, x) in ["qw", "qx", "qy", "qz"].iter().zip([q.w, q.i, q.j, q.k]) {
            if self.naming {
                self.names.push(format!("{prefix}_{name}_{axis}"));
            }
            self.values.push(x);
        }
        self
    }

    /// Columns `{prefix}_{name}_x`, `_y`, `_z`.
    pub fn put3(&mut self, prefix: &str, name: &str, v: &nalgebra::Vector3<f64>) -> &mut Self {
        for (axis, x) in ["x", "y", "z"].iter().zip(v.iter()) {
            if self.naming {
                self.names.push(format!("{prefix}_{name}_{axis}"));
            }
            self.values.push(*x);
        }
        self
    }
}
