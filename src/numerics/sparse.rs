//! Sparse Jacobian storage and its LU factorisation with faer.
//!
//! The sparsity pattern is recorded once from the sequence of `add` calls of one
//! evaluation ([`crate::physics::assembly::PatternRecorder`]); each later evaluation
//! replays values into fixed CSC slots ([`SlotWriter`]). The symbolic factorisation (column
//! ordering, elimination structure) is computed once for the pattern and reused; the
//! numeric factorisation and the solve use preallocated scratch, so the Newton loop does
//! not allocate.

use crate::physics::assembly::{all_finite, Sink};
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
            n,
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

    /// The scales of the next writers: they write the scaled matrix
    /// `diag(row_scale_inv) J diag(col_scale)` (both of length [`Self::dim`]; 1 until
    /// set).
    pub fn set_scales(&mut self, row_scale_inv: &[f64], col_scale: &[f64]) {
        self.slot.set_scales(row_scale_inv, col_scale);
    }

    /// Zero the values and return a sink that replays the recorded call sequence into the
    /// matrix, scaled as [`Self::set_scales`] says.
    pub fn writer(&mut self) -> SlotWriter<'_> {
        self.values.fill(0.0);
        self.factorised = false;
        self.slot.writer(&mut self.values)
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
        if all_finite(b) {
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
/// written with: `row_scale_inv[row] col_scale[col]`, kept from one [`Self::set_scales`]
/// to the next and recomputed only for the entries of the rows and columns whose scales
/// changed (Newton passes powers of two, which stay the same over most solves), so that
/// replaying an evaluation is one multiply-add per entry. Shared by [`SparseLu`] and
/// [`super::bordered::BorderedLu`].
#[derive(Debug, Clone)]
pub(crate) struct Slots {
    /// `(row, col)` of every entry, in call order.
    entries: Vec<(usize, usize)>,
    /// `(slot, scale)` of every entry, in call order.
    scaled: Vec<(usize, f64)>,
    /// The entries of row `r` are `by_row[row_ptr[r]..row_ptr[r + 1]]` (indices into
    /// `entries`); likewise by column.
    row_ptr: Vec<usize>,
    by_row: Vec<usize>,
    col_ptr: Vec<usize>,
    by_col: Vec<usize>,
    /// The scales `scaled` was computed with (1 until the first [`Self::set_scales`]).
    row_scale_inv: Vec<f64>,
    col_scale: Vec<f64>,
    /// Scratch of [`Self::set_scales`]: the rows and columns whose scale changed.
    changed_rows: Vec<usize>,
    changed_cols: Vec<usize>,
}

/// `(ptr, idx)` such that the entries with `key(entry) == k` are
/// `idx[ptr[k]..ptr[k + 1]]` (entries in call order within each key).
fn group_by(
    n: usize,
    entries: &[(usize, usize)],
    key: impl Fn(&(usize, usize)) -> usize,
) -> (Vec<usize>, Vec<usize>) {
    let mut ptr = vec![0usize; n + 1];
    for e in entries {
        ptr[key(e) + 1] += 1;
    }
    for k in 0..n {
        ptr[k + 1] += ptr[k];
    }
    let mut next = ptr.clone();
    let mut idx = vec![0usize; entries.len()];
    for (i, e) in entries.iter().enumerate() {
        let k = key(e);
        idx[next[k]] = i;
        next[k] += 1;
    }
    (ptr, idx)
}

impl Slots {
    /// Slots `slots[k]` for the entries `entries[k]` of an `n x n` matrix, unscaled until
    /// the first [`Self::set_scales`].
    pub(crate) fn new(n: usize, entries: &[(usize, usize)], slots: Vec<usize>) -> Self {
        let (row_ptr, by_row) = group_by(n, entries, |&(r, _)| r);
        let (col_ptr, by_col) = group_by(n, entries, |&(_, c)| c);
        Self {
            entries: entries.to_vec(),
            scaled: slots.into_iter().map(|s| (s, 1.0)).collect(),
            row_ptr,
            by_row,
            col_ptr,
            by_col,
            row_scale_inv: vec![1.0; n],
            col_scale: vec![1.0; n],
            changed_rows: Vec::with_capacity(n),
            changed_cols: Vec::with_capacity(n),
        }
    }

    /// The scales of the next writers: entries are written as
    /// `value row_scale_inv[row] col_scale[col]` (both of length `n`). Only the entries of
    /// rows and columns whose scale differs from the last call's are recomputed.
    pub(crate) fn set_scales(&mut self, row_scale_inv: &[f64], col_scale: &[f64]) {
        // store every new scale first, then recompute the entries of what changed (an
        // entry in a changed row and a changed column is recomputed twice, to the same
        // value)
        fn update(old: &mut [f64], new: &[f64], changed: &mut Vec<usize>) {
            changed.clear();
            for (k, (o, &v)) in old.iter_mut().zip(new).enumerate() {
                if o.to_bits() != v.to_bits() {
                    *o = v;
                    changed.push(k);
                }
            }
        }
        update(
            &mut self.row_scale_inv,
            row_scale_inv,
            &mut self.changed_rows,
        );
        update(&mut self.col_scale, col_scale, &mut self.changed_cols);
        let (rows, cols) = (&self.row_scale_inv, &self.col_scale);
        let by_rows = self
            .changed_rows
            .iter()
            .flat_map(|&r| &self.by_row[self.row_ptr[r]..self.row_ptr[r + 1]]);
        let by_cols = self
            .changed_cols
            .iter()
            .flat_map(|&c| &self.by_col[self.col_ptr[c]..self.col_ptr[c + 1]]);
        for &k in by_rows.chain(by_cols) {
            let (r, c) = self.entries[k];
            self.scaled[k].1 = rows[r] * cols[c];
        }
    }

    /// A writer into `values` with the scales of the last [`Self::set_scales`].
    pub(crate) fn writer<'a>(&'a self, values: &'a mut [f64]) -> SlotWriter<'a> {
        SlotWriter {
            values,
            slots: self.scaled.iter(),
            recorded: self.scaled.len(),
        }
    }
}

/// Replays values into the slots recorded for a pattern, scaled on the way in: the writer
/// of both [`SparseLu`] and [`super::bordered::BorderedLu`].
pub struct SlotWriter<'a> {
    values: &'a mut [f64],
    /// The recorded entries not yet written: (slot in `values`, scale), in call order.
    slots: std::slice::Iter<'a, (usize, f64)>,
    recorded: usize,
}

impl SlotWriter<'_> {
    /// Number of entries written so far (must equal the recorded count).
    pub fn written(&self) -> usize {
        self.recorded - self.slots.len()
    }
}

impl Sink for SlotWriter<'_> {
    /// Add the next recorded entry. Panics past the end of the recorded sequence (an
    /// evaluation whose sequence of entries differs from the one recorded is a bug).
    #[inline]
    fn add(&mut self, _row: usize, _col: usize, value: f64) {
        let Some(&(s, scale)) = self.slots.next() else {
            panic!("more Jacobian entries than the {} recorded", self.recorded);
        };
        self.values[s] += value * scale;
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
            let mut w = lu.writer();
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
    fn changed_scales_rescale_exactly_the_entries_of_their_rows_and_columns() {
        // a 4 x 4 pattern with a duplicate entry, scales changed in one row and one column
        let entries = [
            (0, 0),
            (0, 2),
            (1, 1),
            (2, 0),
            (2, 2),
            (3, 1),
            (3, 3),
            (2, 2),
        ];
        let mut slots = Slots::new(4, &entries, (0..entries.len()).collect());
        let check = |slots: &Slots, rows: &[f64], cols: &[f64]| {
            let mut values = vec![0.0; entries.len()];
            let mut w = slots.writer(&mut values);
            for &(r, c) in &entries {
                w.add(r, c, 1.0);
            }
            for (k, &(r, c)) in entries.iter().enumerate() {
                assert_eq!(values[k], rows[r] * cols[c], "entry {k} ({r}, {c})");
            }
        };
        check(&slots, &[1.0; 4], &[1.0; 4]);
        let (rows, cols) = ([0.5, 2.0, 4.0, 8.0], [3.0, 0.25, 1.0, 16.0]);
        slots.set_scales(&rows, &cols);
        check(&slots, &rows, &cols);
        let (rows, cols) = ([0.5, 2.0, 32.0, 8.0], [3.0, 0.125, 1.0, 16.0]);
        slots.set_scales(&rows, &cols);
        assert_eq!(slots.changed_rows, [2]);
        assert_eq!(slots.changed_cols, [1]);
        check(&slots, &rows, &cols);
    }

    #[test]
    fn singular_matrix_is_an_error_not_a_panic() {
        let entries = [(0, 0), (1, 0)];
        let mut lu = SparseLu::new(2, &entries).unwrap();
        {
            let mut w = lu.writer();
            w.add(0, 0, 1.0);
            w.add(1, 0, 1.0);
        }
        let mut b = [1.0, 1.0];
        let r = lu.factorise().and_then(|_| lu.solve_in_place(&mut b));
        assert!(r.is_err());
    }
}
