//! A direct solver for bordered block-band matrices (thesis Fig. 2-10): a few diagonal
//! blocks that are narrow bands (one per flank clearance), coupled only through a small
//! border (ring and region unknowns).
//!
//! With the unknowns split into band blocks `b` and the border `s`,
//!
//! ```text
//! [ A_1          B_1 ] [x_1]   [r_1]
//! [      ...     ... ] [...] = [...]
//! [          A_k B_k ] [x_k]   [r_k]
//! [ C_1 ... C_k  D   ] [x_s]   [r_s]
//! ```
//!
//! each band `A_b` is factorised (by 2 x 2 blocks without interchanges between cells
//! where it is block tridiagonal and the elimination is safe, as a flank's band is: the
//! block Thomas algorithm; else by banded LU with partial pivoting), `W_b = A_b^-1 B_b`
//! is formed for the (few) non-zero columns of `B_b`, the Schur complement
//! `S = D - sum C_b W_b` is factorised densely, and a solve is two band sweeps and one
//! dense solve. The cost is linear in the number of cells. The caller supplies the same
//! `(row, col)` call sequence as for [`super::sparse::SparseLu`] (the bandwidths are
//! read off it); entries coupling two different bands, or an empty band, make
//! construction fail (the caller then uses the general sparse LU).
//!
//! Storage is one flat value array (bands, their border columns `B`, the sparse border
//! rows `C` and `D`), so that replaying an evaluation is one indexed add per entry, with
//! the row and column scaling applied on the way in ([`BorderedLu::set_scales`],
//! [`BorderedLu::writer`]). `C` is kept sparse (a border row touches a band either
//! everywhere, as a ring's force does, or at one end, as a region's mass balance does),
//! and the forward sweep of a border column starts at its first non-zero row.

use super::sparse::{LinearError, SlotWriter, Slots};
use crate::physics::assembly::all_finite;
use std::ops::Range;

/// One band block: its shape, where its values live and its factorisation workspace.
#[derive(Debug, Clone)]
struct Band {
    /// Global index of the band's first unknown.
    start: usize,
    n: usize,
    /// lower and upper half-bandwidths of the assembled matrix
    kl: usize,
    ku: usize,
    /// LAPACK-style band storage with `kl` extra superdiagonals for pivoting fill:
    /// entry (i, j) at `ab[j * ldab + (kl + ku + i - j)]`.
    ldab: usize,
    /// Offset of the band storage (`ldab * n` values) in the flat value array.
    ab: usize,
    /// Offset of `B` restricted to `bcols` (becomes `W` in place): [`LANES`] columns at a
    /// time, row-interleaved (column `k` of group `g`, row `i` at `(g n + i) LANES + k`;
    /// the last group padded with zero columns).
    w: usize,
    /// Offset of the non-zero entries of `C` (row by row, see `c_ptr`).
    c: usize,
    piv: Vec<usize>,
    /// Whether the band is block tridiagonal in blocks of 2 x 2 (cells of two unknowns
    /// coupled to their neighbours only, as a flank's are), so that it can be factorised
    /// by blocks ([`Band::factorise_blocks`]).
    cells2: bool,
    /// Whether the last factorisation is the block one (else the banded LU in `ab`).
    by_blocks: bool,
    /// After a block factorisation, per cell (two rows): `D'^-1`, `X = D'^-1 U` and `L`,
    /// each 2 x 2 row-major.
    blocks: Vec<[f64; 12]>,
    /// Reciprocals of the diagonal of `U`.
    inv_diag: Vec<f64>,
    /// Border columns that are non-zero in this band's rows.
    bcols: Vec<usize>,
    /// Per group of [`LANES`] border columns, the first local row where one of them is
    /// non-zero.
    gfirst: Vec<usize>,
    /// Border rows that are non-zero in `C`.
    crows: Vec<usize>,
    /// Entries of border row `crows[k]` are `c_ptr[k]..c_ptr[k + 1]` (relative to `c`).
    c_ptr: Vec<usize>,
    /// Local column of every entry of `C`.
    c_col: Vec<usize>,
}

impl Band {
    fn ab_len(&self) -> usize {
        self.ldab * self.n
    }

    /// Factorise `ab`: by blocks if the band has that shape and every pivot block is
    /// well conditioned, else by banded LU with partial pivoting (LAPACK `gbtf2`, in
    /// place).
    fn factorise(&mut self, ab: &mut [f64]) -> Result<(), LinearError> {
        self.by_blocks = self.cells2 && self.factorise_blocks(ab);
        if self.by_blocks {
            return Ok(());
        }
        match self.kl {
            // the flank bands: a cell's (pressure, oil fraction) couples to its neighbours
            3 => self.factorise_k::<3>(ab),
            _ => self.factorise_k::<0>(ab),
        }
    }

    /// [`Self::factorise`] with the inner loops unrolled for `kl == KL` (`KL = 0`: any
    /// `kl`, not unrolled).
    fn factorise_k<const KL: usize>(&mut self, ab: &mut [f64]) -> Result<(), LinearError> {
        let (n, kl, ku, ldab) = (self.n, self.kl, self.ku, self.ldab);
        let kv = ku + kl;
        // zero the fill-in rows
        for col in ab.chunks_exact_mut(ldab) {
            col[..kl].fill(0.0);
        }
        let mut ju = 0usize;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            let dj = j * ldab + kv;
            // pivot search in column j, rows j..=j+km
            let mut p = 0;
            let mut best = ab[dj].abs();
            for (i, v) in ab[dj + 1..=dj + km].iter().enumerate() {
                if v.abs() > best {
                    best = v.abs();
                    p = i + 1;
                }
            }
            self.piv[j] = j + p;
            if best == 0.0 || !best.is_finite() {
                return Err(LinearError::Singular(format!("band pivot {j} is zero")));
            }
            ju = ju.max((j + ku + p).min(n - 1));
            if p != 0 {
                // swap rows j and j+p in columns j..=ju: entry (j, c) at c * ldab + kv + j - c
                for c in j..=ju {
                    let a = c * ldab + kv + j - c;
                    ab.swap(a, a + p);
                }
            }
            let inv = 1.0 / ab[dj];
            self.inv_diag[j] = inv;
            if km == 0 {
                continue;
            }
            let (left, right) = ab.split_at_mut((j + 1) * ldab);
            left[dj + 1..=dj + km].iter_mut().for_each(|l| *l *= inv);
            let lcol = &left[dj + 1..=dj + km];
            for c in (j + 1)..=ju {
                // rows j..=j+km of column c, contiguous
                let base = (c - j - 1) * ldab + kv + j - c;
                let u = right[base];
                if u == 0.0 {
                    continue;
                }
                if KL > 0 && km == KL {
                    let l: &[f64; KL] = lcol.try_into().expect("km == KL");
                    let x: &mut [f64; KL] = (&mut right[base + 1..=base + KL])
                        .try_into()
                        .expect("km == KL");
                    for i in 0..KL {
                        x[i] -= l[i] * u;
                    }
                } else {
                    for (x, l) in right[base + 1..=base + km].iter_mut().zip(lcol) {
                        *x -= l * u;
                    }
                }
            }
        }
        Ok(())
    }

    /// Block LU of a block-tridiagonal band without interchanges between cells: per cell
    /// `j`, `D'_j = D_j - L_j X_{j-1}` and `X_j = D'_j^-1 U_j` (the block Thomas
    /// algorithm), into `blocks`, `ab` left as it is. A quarter of the banded LU's work
    /// and no data-dependent branches. Refused (false) where a pivot block is nearly
    /// singular or the elimination grows (see [`BLOCK_PIVOT_RATIO`],
    /// [`BLOCK_GROWTH`]): then the banded LU with its row interchanges takes over.
    fn factorise_blocks(&mut self, ab: &[f64]) -> bool {
        if (self.kl, self.ku) == (3, 3) {
            self.factorise_blocks_k::<true>(ab)
        } else {
            self.factorise_blocks_k::<false>(ab)
        }
    }

    /// [`Self::factorise_blocks`]; with `FULL` (`kl = ku = 3`, a flank's band) every entry
    /// a cell's blocks read lies inside the band storage, so the reads skip the test for
    /// entries outside it (which are zero), and the band's columns are read as arrays of
    /// the known length `2 kl + ku + 1 = 10`, so that a read checks no bound but its
    /// column's.
    fn factorise_blocks_k<const FULL: bool>(&mut self, ab: &[f64]) -> bool {
        const FULL_LDAB: usize = 10;
        const FULL_KV: usize = 6;
        let (kl, ku, ldab) = (self.kl, self.ku, self.ldab);
        let kv = kl + ku;
        debug_assert!(!FULL || (ldab, kv) == (FULL_LDAB, FULL_KV));
        let (columns, _) = ab.as_chunks::<FULL_LDAB>();
        // entry (i, k) of the band, zero outside it
        let e = |i: usize, k: usize| {
            if FULL {
                columns[k][FULL_KV + i - k]
            } else if k > i + ku || i > k + kl {
                0.0
            } else {
                ab[k * ldab + kv + i - k]
            }
        };
        let cells = self.n / 2;
        let mut xp = [0.0; 4];
        for j in 0..cells {
            let (r0, r1) = (2 * j, 2 * j + 1);
            let mut d = [e(r0, r0), e(r0, r1), e(r1, r0), e(r1, r1)];
            let l = if j > 0 {
                [e(r0, r0 - 2), e(r0, r0 - 1), e(r1, r0 - 2), e(r1, r0 - 1)]
            } else {
                [0.0; 4]
            };
            let lx = [
                l[0] * xp[0] + l[1] * xp[2],
                l[0] * xp[1] + l[1] * xp[3],
                l[2] * xp[0] + l[3] * xp[2],
                l[2] * xp[1] + l[3] * xp[3],
            ];
            let size = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            // (written so that a NaN refuses too)
            if !lx.iter().all(|v| v.abs() <= BLOCK_GROWTH * size) {
                return false;
            }
            for (dv, v) in d.iter_mut().zip(lx) {
                *dv -= v;
            }
            let det = d[0] * d[3] - d[1] * d[2];
            let regular =
                det.abs() > BLOCK_PIVOT_RATIO * ((d[0] * d[3]).abs() + (d[1] * d[2]).abs());
            if !regular {
                return false;
            }
            let id = 1.0 / det;
            let inv = [d[3] * id, -d[1] * id, -d[2] * id, d[0] * id];
            let x = if j + 1 < cells {
                let u = [e(r0, r0 + 2), e(r0, r0 + 3), e(r1, r0 + 2), e(r1, r0 + 3)];
                [
                    inv[0] * u[0] + inv[1] * u[2],
                    inv[0] * u[1] + inv[1] * u[3],
                    inv[2] * u[0] + inv[3] * u[2],
                    inv[2] * u[1] + inv[3] * u[3],
                ]
            } else {
                [0.0; 4]
            };
            self.blocks[j] = [
                inv[0], inv[1], inv[2], inv[3], x[0], x[1], x[2], x[3], l[0], l[1], l[2], l[3],
            ];
            xp = x;
        }
        true
    }

    /// Solve with the block factors for `L` right-hand sides stored row-interleaved,
    /// every one zero above row `first`.
    fn solve_blocks<const L: usize>(&self, x: &mut [[f64; L]], first: usize) {
        let cells = self.n / 2;
        let j0 = first / 2;
        // forward: y_j = D'_j^-1 (b_j - L_j y_{j-1})
        let mut prev = [[0.0; L]; 2];
        for (j, b) in self.blocks.iter().enumerate().take(cells).skip(j0) {
            let (mut r0, mut r1) = (x[2 * j], x[2 * j + 1]);
            if j > j0 {
                for k in 0..L {
                    r0[k] -= b[8] * prev[0][k] + b[9] * prev[1][k];
                    r1[k] -= b[10] * prev[0][k] + b[11] * prev[1][k];
                }
            }
            for k in 0..L {
                prev[0][k] = b[0] * r0[k] + b[1] * r1[k];
                prev[1][k] = b[2] * r0[k] + b[3] * r1[k];
            }
            x[2 * j] = prev[0];
            x[2 * j + 1] = prev[1];
        }
        // backward: x_j = y_j - X_j x_{j+1}
        for j in (0..cells.saturating_sub(1)).rev() {
            let b = &self.blocks[j];
            let (n0, n1) = (x[2 * j + 2], x[2 * j + 3]);
            for k in 0..L {
                x[2 * j][k] -= b[4] * n0[k] + b[5] * n1[k];
                x[2 * j + 1][k] -= b[6] * n0[k] + b[7] * n1[k];
            }
        }
    }

    /// Number of [`LANES`]-wide column groups of `W`.
    fn groups(&self) -> usize {
        self.bcols.len().div_ceil(LANES)
    }

    /// Length of `W` in the value array.
    fn w_len(&self) -> usize {
        self.groups() * self.n * LANES
    }

    /// Solve `A x = b` in place with the factors in `ab`.
    fn solve(&self, ab: &[f64], x: &mut [f64]) {
        let x = x.as_chunks_mut::<1>().0;
        if self.by_blocks {
            return self.solve_blocks(x, 0);
        }
        match (self.kl, self.ku) {
            (3, 3) => self.solve_k::<1, 3, 6>(ab, x, 0),
            _ => self.solve_k::<1, 0, 0>(ab, x, 0),
        }
    }

    /// Solve `A X = B` in place for one group of [`LANES`] columns stored row-interleaved
    /// (`x[i]` is row `i` of all of them); every column must be zero above row `first`
    /// (the forward sweep starts there).
    fn solve_lanes(&self, ab: &[f64], x: &mut [[f64; LANES]], first: usize) {
        if self.by_blocks {
            return self.solve_blocks(x, first);
        }
        match (self.kl, self.ku) {
            (3, 3) => self.solve_k::<LANES, 3, 6>(ab, x, first),
            _ => self.solve_k::<LANES, 0, 0>(ab, x, first),
        }
    }

    /// The band sweeps for `L` right-hand sides stored row-interleaved, with the inner
    /// loops unrolled for `kl == KL` and `kl + ku == KV` (`0, 0`: any bandwidths, not
    /// unrolled). Each row's update of the `L` sides is one short vector operation; the
    /// sweeps themselves are chains of dependent rows.
    fn solve_k<const L: usize, const KL: usize, const KV: usize>(
        &self,
        ab: &[f64],
        x: &mut [[f64; L]],
        first: usize,
    ) {
        let (n, kl, ku, ldab) = (self.n, self.kl, self.ku, self.ldab);
        let kv = ku + kl;
        // forward: apply row interchanges and L; rows j..=j+kl are zero for j + kl < first,
        // so the interchange and the update are no-ops there
        for j in first.saturating_sub(kl)..n {
            let p = self.piv[j];
            if p != j {
                x.swap(j, p);
            }
            let xj = x[j];
            let base = j * ldab + kv + 1;
            if KL > 0 && j + KL < n {
                let l: &[f64; KL] = ab[base..base + KL].try_into().expect("length KL");
                let xs: &mut [[f64; L]; KL] =
                    (&mut x[j + 1..j + 1 + KL]).try_into().expect("length KL");
                for i in 0..KL {
                    for k in 0..L {
                        xs[i][k] -= l[i] * xj[k];
                    }
                }
            } else {
                let km = kl.min(n - 1 - j);
                for (xi, li) in x[j + 1..=j + km].iter_mut().zip(&ab[base..base + km]) {
                    for k in 0..L {
                        xi[k] -= li * xj[k];
                    }
                }
            }
        }
        // backward: U has bandwidth kl + ku; column j holds rows j - kv..=j; the
        // reciprocal of the diagonal keeps a division off every chain
        for j in (0..n).rev() {
            let dj = j * ldab + kv;
            let inv = self.inv_diag[j];
            let mut xj = x[j];
            for v in &mut xj {
                *v *= inv;
            }
            x[j] = xj;
            if KV > 0 && j >= KV {
                let u: &[f64; KV] = ab[dj - KV..dj].try_into().expect("length KV");
                let xs: &mut [[f64; L]; KV] = (&mut x[j - KV..j]).try_into().expect("length KV");
                for i in 0..KV {
                    for k in 0..L {
                        xs[i][k] -= u[i] * xj[k];
                    }
                }
            } else {
                let top = j.saturating_sub(kv);
                for (xi, ui) in x[top..j].iter_mut().zip(&ab[dj - (j - top)..dj]) {
                    for k in 0..L {
                        xi[k] -= ui * xj[k];
                    }
                }
            }
        }
    }
}

/// The forward and backward sweeps of one right-hand side through every band, row by row
/// across the bands: each band's sweep is a chain of dependent rows, and running the
/// (independent) chains side by side lets the processor overlap them. All bands must have
/// the same length and `kl = ku = 3`; `x` is the whole right-hand side.
fn solve_flank_bands(bands: &[Band], vals: &[f64], x: &mut [f64]) {
    const KL: usize = 3;
    const KV: usize = 6;
    let Some(first) = bands.first() else {
        return;
    };
    let (n, ldab) = (first.n, first.ldab);
    for j in 0..n {
        let km = KL.min(n - 1 - j);
        for b in bands {
            let o = b.start + j;
            let p = b.piv[j];
            if p != j {
                x.swap(o, b.start + p);
            }
            let xj = x[o];
            let l = &vals[b.ab + j * ldab + KV + 1..][..km];
            for (xi, li) in x[o + 1..=o + km].iter_mut().zip(l) {
                *xi -= li * xj;
            }
        }
    }
    for j in (0..n).rev() {
        let top = j.min(KV);
        for b in bands {
            let o = b.start + j;
            let xj = x[o] * b.inv_diag[j];
            x[o] = xj;
            let dj = b.ab + j * ldab + KV;
            let u = &vals[dj - top..dj];
            for (xi, ui) in x[o - top..o].iter_mut().zip(u) {
                *xi -= ui * xj;
            }
        }
    }
}

/// The block sweeps of one right-hand side through every band, cell by cell across the
/// bands (as [`solve_flank_bands`] for the banded LU): each band's sweep is a chain of
/// dependent 2 x 2 block operations, and the bands' chains are independent. Every band
/// must be factorised by blocks and have the same length; `x` is the whole right-hand
/// side.
fn solve_blocks_together(bands: &[Band], x: &mut [f64]) {
    let Some(cells) = bands.first().map(|b| b.n / 2).filter(|&c| c > 0) else {
        return;
    };
    // Each cell's update reads and writes its band's values through one fixed-length
    // window of `x` (one bound checked, not one per value).
    // forward: y_j = D'_j^-1 (b_j - L_j y_{j-1})
    for b in bands {
        let f = &b.blocks[0];
        let w: &mut [f64; 2] = (&mut x[b.start..b.start + 2])
            .try_into()
            .expect("two values");
        let [r0, r1] = *w;
        *w = [f[0] * r0 + f[1] * r1, f[2] * r0 + f[3] * r1];
    }
    for j in 1..cells {
        for b in bands {
            let f = &b.blocks[j];
            let o = b.start + 2 * j;
            // the previous cell's y and this cell's right-hand side
            let w: &mut [f64; 4] = (&mut x[o - 2..o + 2]).try_into().expect("four values");
            let [p0, p1, mut r0, mut r1] = *w;
            r0 -= f[8] * p0 + f[9] * p1;
            r1 -= f[10] * p0 + f[11] * p1;
            w[2] = f[0] * r0 + f[1] * r1;
            w[3] = f[2] * r0 + f[3] * r1;
        }
    }
    // backward: x_j = y_j - X_j x_{j+1}
    for j in (0..cells.saturating_sub(1)).rev() {
        for b in bands {
            let f = &b.blocks[j];
            let o = b.start + 2 * j;
            // this cell's y and the next cell's x
            let w: &mut [f64; 4] = (&mut x[o..o + 4]).try_into().expect("four values");
            let (n0, n1) = (w[2], w[3]);
            w[0] -= f[4] * n0 + f[5] * n1;
            w[1] -= f[6] * n0 + f[7] * n1;
        }
    }
}

/// A pivot block `D'` of the block factorisation is refused when `|det D'|` is below this
/// fraction of `|d00 d11| + |d01 d10|` (nearly singular: e.g. a cell full of oil, whose
/// gas row has no pressure derivative, next to no flux).
const BLOCK_PIVOT_RATIO: f64 = 1e-8;

/// The block factorisation is refused when an update `L_j X_{j-1}` exceeds the pivot
/// block's largest entry by this factor (the elimination would amplify round-off).
const BLOCK_GROWTH: f64 = 1e3;

/// Border columns of a band solved together (one row of a group is one vector of `LANES`
/// values); the flank bands have three or four.
const LANES: usize = 4;

/// The bordered block-band solver.
#[derive(Debug, Clone)]
pub struct BorderedLu {
    n: usize,
    bands: Vec<Band>,
    /// Global index of each border unknown.
    border: Vec<usize>,
    /// Whether every band has the same length, so that a right-hand side's block sweeps
    /// can run together ([`solve_blocks_together`]).
    same_length_bands: bool,
    /// Whether every band has the flank shape (`kl = ku = 3`, the same length), so that
    /// a right-hand side's band sweeps run together ([`solve_flank_bands`]).
    same_flank_bands: bool,
    /// All values: per band `ab`, `W` and `C`, then `D` (row-major `m x m`) at `d`.
    vals: Vec<f64>,
    d: usize,
    /// Slot in `vals` of every recorded entry, in call order, with its scale.
    slots: Slots,
    /// Schur complement and its LU factors, row-major.
    s: Vec<f64>,
    /// Row interchanges of the Schur LU.
    spiv: Vec<usize>,
    rs: Vec<f64>,
}

impl BorderedLu {
    /// Build from the band ranges and the recorded `(row, col)` sequence.
    pub fn new(
        n: usize,
        bands: &[Range<usize>],
        entries: &[(usize, usize)],
    ) -> Result<Self, LinearError> {
        let mut band_of = vec![usize::MAX; n];
        for (b, r) in bands.iter().enumerate() {
            if r.is_empty() {
                return Err(LinearError::Symbolic(format!("band {b} is empty")));
            }
            for i in r.clone() {
                if i >= n || band_of[i] != usize::MAX {
                    return Err(LinearError::Symbolic(format!(
                        "band {b} overlaps or is out of range"
                    )));
                }
                band_of[i] = b;
            }
        }
        if let Some(&(r, c)) = entries.iter().find(|&&(r, c)| r >= n || c >= n) {
            return Err(LinearError::Symbolic(format!(
                "entry ({r}, {c}) is outside the {n} x {n} matrix"
            )));
        }
        let mut border_pos = vec![usize::MAX; n];
        let mut border = Vec::new();
        for i in 0..n {
            if band_of[i] == usize::MAX {
                border_pos[i] = border.len();
                border.push(i);
            }
        }
        let m = border.len();
        let nb = bands.len();
        let mut kl = vec![0usize; nb];
        let mut ku = vec![0usize; nb];
        // per band: every entry within a 2 x 2 cell block or its neighbours'
        let mut cells2: Vec<bool> = bands.iter().map(|r| r.len() % 2 == 0).collect();
        // per band: border column -> first local row; (border row, local column) pairs
        let mut bfirst: Vec<std::collections::BTreeMap<usize, usize>> =
            vec![Default::default(); nb];
        let mut cpairs: Vec<Vec<(usize, usize)>> = vec![Vec::new(); nb];
        for &(r, c) in entries {
            match (band_of[r], band_of[c]) {
                (br, bc) if br != usize::MAX && bc != usize::MAX => {
                    if br != bc {
                        return Err(LinearError::Symbolic(format!(
                            "entry ({r}, {c}) couples two bands"
                        )));
                    }
                    if r > c {
                        kl[br] = kl[br].max(r - c);
                    } else {
                        ku[br] = ku[br].max(c - r);
                    }
                    let s0 = bands[br].start;
                    if ((r - s0) / 2).abs_diff((c - s0) / 2) > 1 {
                        cells2[br] = false;
                    }
                }
                (br, usize::MAX) if br != usize::MAX => {
                    let local = r - bands[br].start;
                    let f = bfirst[br].entry(border_pos[c]).or_insert(local);
                    *f = (*f).min(local);
                }
                (usize::MAX, bc) if bc != usize::MAX => {
                    cpairs[bc].push((border_pos[r], c - bands[bc].start))
                }
                _ => {}
            }
        }
        let mut offset = 0usize;
        let mut bs = Vec::with_capacity(nb);
        for (b, r) in bands.iter().enumerate() {
            let len = r.len();
            let ldab = 2 * kl[b] + ku[b] + 1;
            let (bcols, first): (Vec<usize>, Vec<usize>) =
                bfirst[b].iter().map(|(&c, &f)| (c, f)).unzip();
            let pairs = &mut cpairs[b];
            pairs.sort_unstable();
            pairs.dedup();
            let mut crows = Vec::new();
            let mut c_ptr = vec![0usize];
            let mut c_col = Vec::with_capacity(pairs.len());
            for (k, &(row, col)) in pairs.iter().enumerate() {
                if k == 0 || pairs[k - 1].0 != row {
                    if k > 0 {
                        c_ptr.push(k);
                    }
                    crows.push(row);
                }
                c_col.push(col);
            }
            if !pairs.is_empty() {
                c_ptr.push(pairs.len());
            }
            let mut band = Band {
                start: r.start,
                n: len,
                kl: kl[b],
                ku: ku[b],
                ldab,
                ab: offset,
                // set below from the band's own lengths
                w: 0,
                c: 0,
                piv: vec![0; len],
                cells2: cells2[b],
                by_blocks: false,
                blocks: vec![[0.0; 12]; len / 2],
                inv_diag: vec![0.0; len],
                bcols,
                gfirst: first
                    .chunks(LANES)
                    .map(|g| g.iter().copied().min().unwrap_or(0))
                    .collect(),
                crows,
                c_ptr,
                c_col,
            };
            band.w = band.ab + band.ab_len();
            band.c = band.w + band.w_len();
            offset = band.c + band.c_col.len();
            bs.push(band);
        }
        let d = offset;
        let slots = entries
            .iter()
            .map(|&(r, c)| match (band_of[r], band_of[c]) {
                (br, bc) if br != usize::MAX && bc != usize::MAX => {
                    let b = &bs[br];
                    let (i, j) = (r - b.start, c - b.start);
                    b.ab + j * b.ldab + (b.kl + b.ku + i - j)
                }
                (br, usize::MAX) if br != usize::MAX => {
                    let b = &bs[br];
                    let k = b.bcols.binary_search(&border_pos[c]).unwrap_or(0);
                    b.w + ((k / LANES) * b.n + r - b.start) * LANES + k % LANES
                }
                (usize::MAX, bc) if bc != usize::MAX => {
                    let b = &bs[bc];
                    let k = b.crows.binary_search(&border_pos[r]).unwrap_or(0);
                    let cols = &b.c_col[b.c_ptr[k]..b.c_ptr[k + 1]];
                    let e = cols.binary_search(&(c - b.start)).unwrap_or(0);
                    b.c + b.c_ptr[k] + e
                }
                _ => d + border_pos[r] * m + border_pos[c],
            })
            .collect();
        let slots = Slots::new(n, entries, slots);
        let same_length_bands = bs.iter().all(|b| b.n == bs[0].n);
        let same_flank_bands = same_length_bands && bs.iter().all(|b| (b.kl, b.ku) == (3, 3));
        Ok(Self {
            n,
            same_length_bands,
            same_flank_bands,
            bands: bs,
            border,
            vals: vec![0.0; d + m * m],
            d,
            slots,
            s: vec![0.0; m * m],
            spiv: vec![0; m],
            rs: vec![0.0; m],
        })
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// The scales of the next writers: they write the scaled matrix
    /// `diag(row_scale_inv) J diag(col_scale)` (both of length [`Self::dim`]; 1 until
    /// set).
    pub fn set_scales(&mut self, row_scale_inv: &[f64], col_scale: &[f64]) {
        self.slots.set_scales(row_scale_inv, col_scale);
    }

    /// Zero the values and return a sink replaying the recorded sequence into the matrix,
    /// scaled as [`Self::set_scales`] says.
    pub fn writer(&mut self) -> SlotWriter<'_> {
        self.vals.fill(0.0);
        self.slots.writer(&mut self.vals)
    }

    /// Factorise: bands, `W = A^-1 B`, and the dense Schur complement.
    pub fn factorise(&mut self) -> Result<(), LinearError> {
        let m = self.border.len();
        self.s.copy_from_slice(&self.vals[self.d..]);
        for b in &mut self.bands {
            let n = b.n;
            let blk = &mut self.vals[b.ab..b.c + b.c_col.len()];
            let (ab, rest) = blk.split_at_mut(b.ab_len());
            let (w, c) = rest.split_at_mut(b.w_len());
            b.factorise(ab)?;
            // whole groups of LANES values (w_len)
            let w = w.as_chunks_mut::<LANES>().0;
            for (rows, &first) in w.chunks_exact_mut(n).zip(&b.gfirst) {
                b.solve_lanes(ab, rows, first);
            }
            // S -= C W on the non-zero rows of C and columns bcols
            for (ci, &r) in b.crows.iter().enumerate() {
                let range = b.c_ptr[ci]..b.c_ptr[ci + 1];
                let (cv, cc) = (&c[range.clone()], &b.c_col[range]);
                for (rows, cols) in w.chunks_exact(n).zip(b.bcols.chunks(LANES)) {
                    let mut dot = [0.0; LANES];
                    for (v, &j) in cv.iter().zip(cc) {
                        for (d, wk) in dot.iter_mut().zip(rows[j]) {
                            *d += v * wk;
                        }
                    }
                    for (&bc, d) in cols.iter().zip(dot) {
                        self.s[r * m + bc] -= d;
                    }
                }
            }
        }
        // dense LU with partial pivoting, row-major
        for j in 0..m {
            let mut p = j;
            let mut best = self.s[j * m + j].abs();
            for i in (j + 1)..m {
                let v = self.s[i * m + j].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return Err(LinearError::Singular(format!("border pivot {j} is zero")));
            }
            self.spiv[j] = p;
            if p != j {
                for c in 0..m {
                    self.s.swap(j * m + c, p * m + c);
                }
            }
            let d = self.s[j * m + j];
            for i in (j + 1)..m {
                let l = self.s[i * m + j] / d;
                self.s[i * m + j] = l;
                if l != 0.0 {
                    for c in (j + 1)..m {
                        self.s[i * m + c] -= l * self.s[j * m + c];
                    }
                }
            }
        }
        Ok(())
    }

    /// Solve in place with the factors.
    pub fn solve_in_place(&mut self, x: &mut [f64]) -> Result<(), LinearError> {
        let m = self.border.len();
        for (k, &g) in self.border.iter().enumerate() {
            self.rs[k] = x[g];
        }
        // y_b = A_b^-1 r_b; r_s -= C_b y_b
        if self.same_length_bands && self.bands.iter().all(|b| b.by_blocks) {
            solve_blocks_together(&self.bands, x);
        } else if self.same_flank_bands && !self.bands.iter().any(|b| b.by_blocks) {
            solve_flank_bands(&self.bands, &self.vals, x);
        } else {
            for b in &self.bands {
                b.solve(
                    &self.vals[b.ab..b.ab + b.ab_len()],
                    &mut x[b.start..b.start + b.n],
                );
            }
        }
        for b in &self.bands {
            let c = &self.vals[b.c..b.c + b.c_col.len()];
            border_dots(
                &b.crows,
                &b.c_ptr,
                c,
                &b.c_col,
                &x[b.start..b.start + b.n],
                &mut self.rs,
            );
        }
        // x_s = S^-1 r_s: the factorisation swapped whole rows (multipliers included),
        // so all interchanges are applied first, then the unit-lower solve
        for j in 0..m {
            let p = self.spiv[j];
            if p != j {
                self.rs.swap(j, p);
            }
        }
        for j in 0..m {
            let v = self.rs[j];
            for i in (j + 1)..m {
                self.rs[i] -= self.s[i * m + j] * v;
            }
        }
        for j in (0..m).rev() {
            let mut v = self.rs[j];
            for c in (j + 1)..m {
                v -= self.s[j * m + c] * self.rs[c];
            }
            self.rs[j] = v / self.s[j * m + j];
        }
        // x_b = y_b - W_b x_s
        for b in &self.bands {
            let w = self.vals[b.w..b.w + b.w_len()].as_chunks::<LANES>().0;
            let xb = &mut x[b.start..b.start + b.n];
            for (rows, cols) in w.chunks_exact(b.n).zip(b.bcols.chunks(LANES)) {
                let mut v = [0.0; LANES];
                for (vk, &bc) in v.iter_mut().zip(cols) {
                    *vk = self.rs[bc];
                }
                for (xi, wi) in xb.iter_mut().zip(rows) {
                    *xi -= wi.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>();
                }
            }
        }
        for (k, &g) in self.border.iter().enumerate() {
            x[g] = self.rs[k];
        }
        if all_finite(x) {
            Ok(())
        } else {
            Err(LinearError::NonFinite)
        }
    }
}

/// `rs[crows[k]] -= C_k . xb` for the sparse border rows `C_k` (entries
/// `c[c_ptr[k]..c_ptr[k + 1]]` in the columns `cols` of the same range), two rows at a time:
/// a flank's lift and twist rows each have an entry in every cell's pressure column, and one
/// row's sum is a chain of dependent additions, so two chains side by side take the time of
/// one. Each row's sum is added up in its own order from -0.0 (as `Iterator::sum` does):
/// the same values to the bit as one row at a time.
fn border_dots(
    crows: &[usize],
    c_ptr: &[usize],
    c: &[f64],
    cols: &[usize],
    xb: &[f64],
    rs: &mut [f64],
) {
    let dot = |range: std::ops::Range<usize>| -> f64 {
        c[range.clone()]
            .iter()
            .zip(&cols[range])
            .fold(-0.0, |d, (v, &j)| d + v * xb[j])
    };
    let mut pairs = crows.chunks_exact(2);
    let mut k = 0;
    for rows in &mut pairs {
        let (a, b) = (c_ptr[k]..c_ptr[k + 1], c_ptr[k + 1]..c_ptr[k + 2]);
        let common = a.len().min(b.len());
        let (mut da, mut db) = (-0.0f64, -0.0f64);
        for ((va, ja), (vb, jb)) in c[a.start..a.start + common]
            .iter()
            .zip(&cols[a.start..a.start + common])
            .zip(
                c[b.start..b.start + common]
                    .iter()
                    .zip(&cols[b.start..b.start + common]),
            )
        {
            da += va * xb[*ja];
            db += vb * xb[*jb];
        }
        for (v, &j) in c[a.start + common..a.end]
            .iter()
            .zip(&cols[a.start + common..a.end])
        {
            da += v * xb[j];
        }
        for (v, &j) in c[b.start + common..b.end]
            .iter()
            .zip(&cols[b.start + common..b.end])
        {
            db += v * xb[j];
        }
        rs[rows[0]] -= da;
        rs[rows[1]] -= db;
        k += 2;
    }
    if let [r] = pairs.remainder() {
        rs[*r] -= dot(c_ptr[k]..c_ptr[k + 1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::assembly::{DenseSink, Sink};

    #[test]
    fn border_dots_two_at_a_time_are_the_dots_one_at_a_time_to_the_bit() {
        let mut g = Lcg(7);
        let xb: Vec<f64> = (0..9).map(|_| g.next()).collect();
        // rows of 5, 3, 9 and 4 entries, then an odd one out of 2
        let lens = [5usize, 3, 9, 4, 2];
        let crows = [3usize, 0, 4, 1, 2];
        let mut c_ptr = vec![0];
        let (mut c, mut cols) = (Vec::new(), Vec::new());
        for &n in &lens {
            for j in 0..n {
                c.push(g.next() * 1e3);
                cols.push((j * 7 + n) % 9);
            }
            c_ptr.push(c.len());
        }
        for rows in [&crows[..], &crows[..4], &crows[..1], &[]] {
            let mut rs: Vec<f64> = (0..5).map(|_| g.next()).collect();
            let mut want = rs.clone();
            for (k, &r) in rows.iter().enumerate() {
                let dot: f64 = (c_ptr[k]..c_ptr[k + 1]).map(|e| c[e] * xb[cols[e]]).sum();
                want[r] -= dot;
            }
            border_dots(rows, &c_ptr, &c, &cols, &xb, &mut rs);
            assert_eq!(rs, want, "{} rows", rows.len());
        }
    }

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// Solve the bordered system given by `entries`/`values` (duplicates summed), scaled
    /// by powers of ten, and compare with the known solution through the dense matrix.
    fn check(
        n: usize,
        bands: &[Range<usize>],
        entries: &[(usize, usize)],
        values: &[f64],
    ) -> BorderedLu {
        let mut lu = BorderedLu::new(n, bands, entries).unwrap();
        let mut dense = DenseSink::new(n);
        // scaled: diag(1/rs) J diag(cs)
        let rs: Vec<f64> = (0..n).map(|i| 10f64.powi((i % 7) as i32 - 3)).collect();
        let cs: Vec<f64> = (0..n).map(|i| 10f64.powi((i % 5) as i32 - 2)).collect();
        let rs_inv: Vec<f64> = rs.iter().map(|v| 1.0 / v).collect();
        {
            lu.set_scales(&rs_inv, &cs);
            let mut w = lu.writer();
            for (&(r, c), &v) in entries.iter().zip(values) {
                w.add(r, c, v);
                dense.add(r, c, v);
            }
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; n];
        for r in 0..n {
            for c in 0..n {
                b[r] += dense.get(r, c) * cs[c] / rs[r] * x[c];
            }
        }
        lu.factorise().unwrap();
        lu.solve_in_place(&mut b).unwrap();
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-8, "{i}: {} vs {}", b[i], x[i]);
        }
        lu
    }

    /// Band entries of half-width 3 for `bands`, with zero diagonals every third row (so
    /// that the band LU must pivot).
    fn band_entries(bands: &[Range<usize>], rng: &mut Lcg) -> (Vec<(usize, usize)>, Vec<f64>) {
        let mut entries = Vec::new();
        let mut values = Vec::new();
        for b in bands {
            for i in b.clone() {
                for j in b.clone() {
                    if i.abs_diff(j) <= 3 {
                        entries.push((i, j));
                        values.push(if i == j && i % 3 == 0 {
                            0.0
                        } else {
                            rng.next() + if i == j { 2.0 } else { 0.0 }
                        });
                    }
                }
            }
        }
        (entries, values)
    }

    /// Dense border-border block without a diagonal boost (the Schur complement needs row
    /// interchanges).
    fn border_block(
        border: Range<usize>,
        rng: &mut Lcg,
        e: &mut Vec<(usize, usize)>,
        v: &mut Vec<f64>,
    ) {
        for r in border.clone() {
            for c in border.clone() {
                e.push((r, c));
                v.push(rng.next());
            }
        }
    }

    #[test]
    fn solves_a_bordered_band_system_like_a_dense_solver() {
        // two bands of 12 and a border of 4 coupled to every other row
        let bands = [0..12, 12..24];
        let mut rng = Lcg(3);
        let (mut entries, mut values) = band_entries(&bands, &mut rng);
        for b in &bands {
            for i in b.clone() {
                for s in 24..28 {
                    if (i + s) % 2 == 0 {
                        entries.push((i, s));
                        values.push(rng.next());
                        entries.push((s, i));
                        values.push(rng.next());
                    }
                }
            }
        }
        border_block(24..28, &mut rng, &mut entries, &mut values);
        check(28, &bands, &entries, &values);
    }

    #[test]
    fn border_coupled_at_one_end_of_a_band_and_duplicate_entries() {
        // like a region's pressure: border columns that touch only the last rows (or only
        // the first) of a band, so the forward sweep starts late; border rows that touch
        // a few cells, written twice (duplicates are summed)
        let bands = [0..16, 16..30];
        let mut rng = Lcg(11);
        let (mut entries, mut values) = band_entries(&bands, &mut rng);
        for (row, col) in [(14, 30), (15, 30), (13, 31), (16, 31), (17, 32), (29, 32)] {
            entries.push((row, col));
            values.push(rng.next());
        }
        for (row, col) in [
            (30, 15),
            (30, 15),
            (30, 14),
            (31, 16),
            (32, 29),
            (32, 0),
            (31, 31),
        ] {
            entries.push((row, col));
            values.push(rng.next());
        }
        border_block(30..33, &mut rng, &mut entries, &mut values);
        check(33, &bands, &entries, &values);
    }

    #[test]
    fn more_border_columns_than_one_group_of_lanes() {
        // six border columns touch the first band (two groups of LANES, the second
        // padded), starting at different rows; three touch the second
        let bands = [0..14, 14..25];
        let mut rng = Lcg(17);
        let (mut entries, mut values) = band_entries(&bands, &mut rng);
        for (k, s) in (25..31).enumerate() {
            for i in (2 * k)..14 {
                entries.push((i, s));
                values.push(rng.next());
            }
            entries.push((s, 13 - k));
            values.push(rng.next());
        }
        for s in [25, 28, 30] {
            for i in 14..25 {
                entries.push((i, s));
                values.push(rng.next());
                entries.push((s, i));
                values.push(rng.next());
            }
        }
        border_block(25..31, &mut rng, &mut entries, &mut values);
        check(31, &bands, &entries, &values);
    }

    #[test]
    fn other_bandwidths_take_the_general_path() {
        // half-width 2 (not the unrolled flank case): band entries |i - j| <= 2
        let bands = [0..10, 10..19];
        let mut rng = Lcg(5);
        let (e, v) = band_entries(&bands, &mut rng);
        let (mut entries, mut values): (Vec<_>, Vec<_>) = e
            .into_iter()
            .zip(v)
            .filter(|&((i, j), _)| i.abs_diff(j) <= 2)
            .unzip();
        for i in [0, 4, 9, 10, 18] {
            entries.push((i, 19));
            values.push(rng.next());
            entries.push((19, i));
            values.push(rng.next());
        }
        border_block(19..21, &mut rng, &mut entries, &mut values);
        entries.push((20, 3));
        values.push(rng.next());
        check(21, &bands, &entries, &values);
    }

    /// Block-tridiagonal band entries (cells of two unknowns coupled to their neighbours),
    /// the diagonal blocks boosted; the diagonal block of local cell `zero_cell` (if any)
    /// is zero, so that only row interchanges between cells can factorise the band.
    fn block_entries(
        bands: &[Range<usize>],
        rng: &mut Lcg,
        zero_cell: Option<usize>,
    ) -> (Vec<(usize, usize)>, Vec<f64>) {
        let mut entries = Vec::new();
        let mut values = Vec::new();
        for b in bands {
            for i in b.clone() {
                for j in b.clone() {
                    let (ci, cj) = ((i - b.start) / 2, (j - b.start) / 2);
                    if ci.abs_diff(cj) <= 1 {
                        entries.push((i, j));
                        values.push(if ci == cj && Some(ci) == zero_cell {
                            0.0
                        } else {
                            rng.next() + if i == j { 3.0 } else { 0.0 }
                        });
                    }
                }
            }
        }
        (entries, values)
    }

    /// `check` on two block-tridiagonal bands (12 unknowns and `second` unknowns) with a
    /// border of three touching both ends of each and one column everywhere; returns
    /// whether each band was factorised by blocks.
    fn check_block_bands(second: usize, zero_cell: Option<usize>) -> Vec<bool> {
        let nb = 12 + second;
        let bands = [0..12, 12..nb];
        let mut rng = Lcg(23);
        let (mut entries, mut values) = block_entries(&bands, &mut rng, zero_cell);
        let (s0, s1, s2) = (nb, nb + 1, nb + 2);
        for (row, col) in [(0, s0), (11, s1), (12, s1), (nb - 1, s0), (s0, 5), (s1, 16)] {
            entries.push((row, col));
            values.push(rng.next());
        }
        for i in 0..nb {
            entries.push((i, s2));
            values.push(rng.next());
            entries.push((s2, i));
            values.push(rng.next());
        }
        border_block(nb..nb + 3, &mut rng, &mut entries, &mut values);
        let lu = check(nb + 3, &bands, &entries, &values);
        lu.bands.iter().map(|b| b.by_blocks).collect()
    }

    #[test]
    fn block_tridiagonal_bands_are_factorised_by_blocks() {
        // bands of different lengths: solved one after the other
        assert_eq!(check_block_bands(10, None), [true, true]);
    }

    #[test]
    fn block_bands_of_one_length_are_solved_side_by_side() {
        // (solve_blocks_together)
        assert_eq!(check_block_bands(12, None), [true, true]);
    }

    #[test]
    fn block_bands_narrower_than_a_flank_are_factorised_by_blocks() {
        // cells coupled to their neighbours without the corner entries three apart:
        // kl = ku = 2, the block factorisation's general path (entries outside the band
        // read as zero)
        let bands = [0..12, 12..24];
        let mut rng = Lcg(29);
        let (e, v) = block_entries(&bands, &mut rng, None);
        let (mut entries, mut values): (Vec<_>, Vec<_>) = e
            .into_iter()
            .zip(v)
            .filter(|&((r, c), _)| r.abs_diff(c) < 3)
            .unzip();
        for i in 0..24 {
            entries.push((i, 24));
            values.push(rng.next());
            entries.push((24, i));
            values.push(rng.next());
        }
        border_block(24..25, &mut rng, &mut entries, &mut values);
        let lu = check(25, &bands, &entries, &values);
        assert!(lu
            .bands
            .iter()
            .all(|b| b.by_blocks && (b.kl, b.ku) == (2, 2)));
    }

    #[test]
    fn a_singular_pivot_block_hands_the_band_to_the_pivoting_lu() {
        // cell 2 of each band has a zero diagonal block: the block elimination refuses,
        // the banded LU interchanges rows between cells
        assert_eq!(check_block_bands(10, Some(2)), [false, false]);
        assert_eq!(check_block_bands(12, Some(2)), [false, false]);
    }

    #[test]
    fn coupling_between_bands_is_refused() {
        let r = BorderedLu::new(4, &[0..2, 2..4], &[(0, 0), (0, 3)]);
        assert!(r.is_err());
        // so are an empty band and an entry outside the matrix
        assert!(BorderedLu::new(4, &[0..2, 2..2], &[(0, 0)]).is_err());
        assert!(BorderedLu::new(4, &[0..2, 2..4], &[(0, 4)]).is_err());
    }
}
