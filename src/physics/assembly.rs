//! Where elements write their Jacobian entries.
//!
//! Every element adds `(row, column, value)` triplets through a [`Sink`]. The sequence of
//! `add` calls of one evaluation does not depend on the state (an entry that happens to be
//! zero is still added), so a sparse solver can record the sequence once and afterwards
//! only replay values into fixed slots.

/// Receives Jacobian entries. Duplicates are summed.
pub trait Sink {
    /// Add `value` to entry `(row, col)`.
    fn add(&mut self, row: usize, col: usize, value: f64);
    /// Whether entries are wanted at all (the residual-only evaluation says no).
    fn wants_jacobian(&self) -> bool {
        true
    }
}

/// A sink that drops everything: residual-only evaluation.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoJacobian;

impl Sink for NoJacobian {
    fn add(&mut self, _row: usize, _col: usize, _value: f64) {}
    fn wants_jacobian(&self) -> bool {
        false
    }
}

/// Records the `(row, col)` sequence of one evaluation.
#[derive(Debug, Default, Clone)]
pub struct PatternRecorder {
    /// The entries, in call order.
    pub entries: Vec<(usize, usize)>,
}

impl Sink for PatternRecorder {
    fn add(&mut self, row: usize, col: usize, _value: f64) {
        self.entries.push((row, col));
    }
}

/// Dense row-major matrix, for tests and finite-difference checks.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseSink {
    /// Dimension.
    pub n: usize,
    /// Row-major values.
    pub values: Vec<f64>,
}

impl DenseSink {
    /// A zero `n x n` matrix.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            values: vec![0.0; n * n],
        }
    }

    /// Entry `(row, col)`.
    pub fn get(&self, row: usize, col: usize) -> f64 {
        self.values[row * self.n + col]
    }
}

impl Sink for DenseSink {
    fn add(&mut self, row: usize, col: usize, value: f64) {
        self.values[row * self.n + col] += value;
    }
}

/// Whether every value of `x` is finite: an OR over the exponent bits (all ones for an
/// infinity or a NaN) that vectorises, where the short-circuiting `iter().all(is_finite)`
/// took one branch per value. Called on every residual and on every linear solution.
pub fn all_finite(x: &[f64]) -> bool {
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    x.iter().fold(0u64, |bad, v| {
        bad | u64::from(v.to_bits() & EXPONENT == EXPONENT)
    }) == 0
}

#[cfg(test)]
mod tests {
    #[test]
    fn all_finite_sees_an_infinity_or_a_nan_anywhere() {
        let mut x = [1.0, -0.0, f64::MAX, f64::MIN_POSITIVE, 5e-324, -3.0, 2.0];
        assert!(super::all_finite(&x));
        assert!(super::all_finite(&[]));
        for k in 0..x.len() {
            for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN] {
                let keep = x[k];
                x[k] = bad;
                assert!(!super::all_finite(&x), "{bad} at {k}");
                x[k] = keep;
            }
        }
    }
}
