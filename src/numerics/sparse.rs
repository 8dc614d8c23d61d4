//! Sparse Jacobian storage and its LU factorisation with faer.
//!
//! The sparsity pattern is recorded once from the sequence of `add` calls of one
//! evaluation ([`crate::physics::assembly::PatternRecorder`]); each later evaluation
//! replays values into fixed CSC slots ([`SlotWriter`]). The symbolic factorisation (column
//! ordering, elimination structure) is computed once for the pattern and reused; the
//! numeric factorisation and the solve use preallocated scratch, so the Newton loop does
//! not allocate.

use crate::physics::assembly::Sink;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{
    factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

/// Why a linear solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearError {
    /// The symbolic analysis failed (out of memory or a malformed pattern).
    #[error("symbolic LU analysis failed: {0}")]
    Symbolic(String),
    /// The numeric factorisation failed: the Jacobian is singular.
    #[error("the Jacobian is singular (LU failed: {0})")]
    Singular(String),
    /// The solution contains NaN or infinity.
    #[error("the linear solve produced a non-finite value")]
    NonFinite,
}

/// A square sparse matrix in CSC form with a fixed pattern and its LU factors.
pub struct SparseLu {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// CSC slot of each recorded `add` call, in call order, with its scale.
    slot: Slots,
    /// Values, CSC order.
    pub values: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    factorised: bool,
    stack: MemBuffer,
}

impl std::fmt::Debug for SparseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseLu")
            .field("n", &self.n)
            .field("nnz", &self.row_idx.len())
            .finish()
    }
}

impl SparseLu {
    /// Build the pattern from recorded `(row, col)` calls and analyse it symbolically.
    pub fn new(n: usize, entries: &[(usize, usize)]) -> Result<Self, LinearError> {
        let mut pairs: Vec<(usize, usize)> = entries.iter().map(|&(r, c)| (c, r)).collect();
        // every diagonal entry is in the pattern, so pivoting has room to work
        pairs.extend((0..n).map(|i| (i, i)));
        pairs.sort_unstable();
        pairs.dedup();
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(pairs.len());
        for &(c, r) in &pairs {
            col_ptr[c + 1] += 1;
            row_idx.push(r);
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let slot = Slots::new(
            entries,
            entries
                .iter()
                .map(|&(r, c)| {
                    let range = col_ptr[c]..col_ptr[c + 1];
                    let pos = row_idx[range.clone()].binary_search(&r).unwrap_or(0);
                    range.start + pos
                })
                .collect(),
        );
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let params = LuSymbolicParams {
            // measured on the HD baseline at 40 cells: supernodal 0.27 ms per numeric LU,
            // simplicial (faer's automatic choice here) 0.48 ms
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_lu(sym, params)
            .map_err(|e| LinearError::Symbolic(format!("{e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let stack = MemBuffer::try_new(req).map_err(|e| LinearError::Symbolic(format!("{e:?}")))?;
        let nnz = row_idx.len();
        Ok(Self {
            n,
            col_ptr,
            row_idx,
            slot,
            values: vec![0.0; nnz],
            symbolic,
            numeric: NumericLu::new(),
            factorised: false,
            stack,
        })
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Zero the values and return a sink that replays the recorded call sequence into the
    /// scaled matrix `diag(row_scale_inv) J diag(col_scale)` (both of length
    /// [`Self::dim`]).
    pub fn writer<'a>(
        &'a mut self,
        row_scale_inv: &'a [f64],
        col_scale: &'a [f64],
    ) -> SlotWriter<'a> {
        self.values.fill(0.0);
        self.factorised = false;
        self.slot.writer(&mut self.values, row_scale_inv, col_scale)
    }

    /// Numeric LU of the current values (the symbolic analysis is reused).
    pub fn factorise(&mut self) -> Result<(), LinearError> {
        let mat = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(
                self.n,
                self.n,
                &self.col_ptr,
                None,
                &self.row_idx,
            ),
            &self.values,
        );
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                mat,
                Par::Seq,
                MemStack::new(&mut self.stack),
                Default::default(),
            )
            .map_err(|e| LinearError::Singular(format!("{e:?}")))?;
        self.factorised = true;
        Ok(())
    }

    /// Solve `A x = b` in place with the last factorisation.
    pub fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearError> {
        if !self.factorised {
            self.factorise()?;
        }
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let rhs = MatMut::from_column_major_slice_mut(b, self.n, 1);
        lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.stack));
        if b.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(LinearError::NonFinite)
        }
    }

    /// `y = A x` with the current (possibly scaled) values.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..self.n {
            for k in self.col_ptr[c]..self.col_ptr[c + 1] {
                y[self.row_idx[k]] += self.values[k] * x[c];
            }
        }
    }
}

/// The value slot of every entry of a recorded `add` sequence, and the scale each is
/// written with: `row_scale_inv[row] col_scale[col]`, recomputed only when the scales
/// change (once per Newton solve), so that replaying an evaluation is one multiply-add
/// per entry. Shared by [`SparseLu`] and [`super::bordered::BorderedLu`].
#[derive(Debug, Clone)]
pub(crate) struct Slots {
    /// `(row, col)` of every entry, in call order.
    entries: Vec<(usize, usize)>,
    /// `(slot, scale)` of every entry, in call order.
    scaled: Vec<(usize, f64)>,
    /// The scales `scaled` was computed with.
    row_scale_inv: Vec<f64>,
    col_scale: Vec<f64>,
}

impl Slots {
    /// Slots `slots[k]` for the entries `entries[k]`, unscaled until the first writer.
    pub(crate) fn new(entries: &[(usize, usize)], slots: Vec<usize>) -> Self {
        Self {
            entries: entries.to_vec(),
            scaled: slots.into_iter().map(|s| (s, 1.0)).collect(),
            row_scale_inv: Vec::new(),
            col_scale: Vec::new(),
        }
    }

    /// A writer into `values` with the given scales (recomputing the entries' scales if
    /// they are not those of the last writer).
    pub(crate) fn writer<'a>(
        &'a mut self,
        values: &'a mut [f64],
        row_scale_inv: &[f64],
        col_scale: &[f64],
    ) -> SlotWriter<'a> {
        if self.row_scale_inv != row_scale_inv || self.col_scale != col_scale {
            self.row_scale_inv.clear();
            self.row_scale_inv.extend_from_slice(row_scale_inv);
            self.col_scale.clear();
            self.col_scale.extend_from_slice(col_scale);
            for ((_, scale), &(r, c)) in self.scaled.iter_mut().zip(&self.entries) {
                *scale = row_scale_inv[r] * col_scale[c];
            }
        }
        SlotWriter {
            values,
            scaled: &self.scaled,
            cursor: 0,
        }
    }
}

/// Replays values into the slots recorded for a pattern, scaled on the way in: the writer
/// of both [`SparseLu`] and [`super::bordered::BorderedLu`] (see [`Slots`]).
pub struct SlotWriter<'a> {
    values: &'a mut [f64],
    scaled: &'a [(usize, f64)],
    cursor: usize,
}

impl SlotWriter<'_> {
    /// Number of entries written so far (must equal the recorded count).
    pub fn written(&self) -> usize {
        self.cursor
    }
}

impl Sink for SlotWriter<'_> {
    #[inline]
    fn add(&mut self, _row: usize, _col: usize, value: f64) {
        let (s, scale) = self.scaled[self.cursor];
        self.values[s] += value * scale;
        self.cursor += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::assembly::PatternRecorder;

    #[test]
    fn solves_a_small_unsymmetric_system_with_duplicates() {
        // A = [[4, 1, 0], [2, 5, 1], [0, 3, 6]] written with a duplicate entry
        let adds = [
            (0, 0, 3.0),
            (0, 0, 1.0),
            (0, 1, 1.0),
            (1, 0, 2.0),
            (1, 1, 5.0),
            (1, 2, 1.0),
            (2, 1, 3.0),
            (2, 2, 6.0),
        ];
        let mut rec = PatternRecorder::default();
        for &(r, c, v) in &adds {
            rec.add(r, c, v);
        }
        let mut lu = SparseLu::new(3, &rec.entries).unwrap();
        {
            let mut w = lu.writer(&[1.0; 3], &[1.0; 3]);
            for &(r, c, v) in &adds {
                w.add(r, c, v);
            }
            assert_eq!(w.written(), adds.len());
        }
        let x = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        lu.mul_vec(&x, &mut b);
        lu.factorise().unwrap();
        lu.solve_in_place(&mut b).unwrap();
        for k in 0..3 {
            assert!((b[k] - x[k]).abs() < 1e-14);
        }
    }

    #[test]
    fn singular_matrix_is_an_error_not_a_panic() {
        let entries = [(0, 0), (1, 0)];
        let mut lu = SparseLu::new(2, &entries).unwrap();
        {
            let mut w = lu.writer(&[1.0; 2], &[1.0; 2]);
            w.add(0, 0, 1.0);
            w.add(1, 0, 1.0);
        }
        let mut b = [1.0, 1.0];
        let r = lu.factorise().and_then(|_| lu.solve_in_place(&mut b));
        assert!(r.is_err());
    }
}
