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
//! each band `A_b` is factorised by banded LU with partial pivoting, `W_b = A_b^-1 B_b`
//! is formed for the (few) non-zero columns of `B_b`, the Schur complement
//! `S = D - sum C_b W_b` is factorised densely, and a solve is two band sweeps and one
//! dense solve. The cost is linear in the number of cells. The caller supplies the same
//! `(row, col)` call sequence as for [`super::sparse::SparseLu`]; entries coupling two
//! different bands, or falling outside a band's bandwidth, make construction fail (the
//! caller then uses the general sparse LU).

use super::sparse::LinearError;
use crate::physics::assembly::Sink;
use std::ops::Range;

/// Where one recorded entry lives.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Loc {
    /// Band `b`, local row, local column.
    Band(usize, usize, usize),
    /// Border column of band `b`: local row, border column.
    B(usize, usize, usize),
    /// Border row coupled to band `b`: border row, local column.
    C(usize, usize, usize),
    /// Border-border.
    D(usize, usize),
}

/// One band block with its factorisation workspace.
#[derive(Debug, Clone)]
struct Band {
    start: usize,
    n: usize,
    /// lower and upper half-bandwidths of the assembled matrix
    kl: usize,
    ku: usize,
    /// LAPACK-style band storage with `kl` extra superdiagonals for pivoting fill:
    /// entry (i, j) at `ab[j * ldab + (kl + ku + i - j)]`.
    ldab: usize,
    ab: Vec<f64>,
    piv: Vec<usize>,
    /// Border columns that are non-zero in this band's rows.
    bcols: Vec<usize>,
    /// `B` restricted to `bcols`, column-major `n x bcols.len()`; becomes `W` in place.
    w: Vec<f64>,
    /// `C`, row-major `m x n`.
    c: Vec<f64>,
    /// Border rows that are non-zero in `C`.
    crows: Vec<usize>,
}

impl Band {
    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        j * self.ldab + (self.kl + self.ku + i - j)
    }

    /// Banded LU with partial pivoting (LAPACK `gbtf2`).
    fn factorise(&mut self) -> Result<(), LinearError> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let kv = ku + kl;
        // zero the fill-in rows
        for j in 0..n {
            for r in 0..kl {
                self.ab[j * self.ldab + r] = 0.0;
            }
        }
        let mut ju = 0usize;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            // pivot search in column j, rows j..=j+km
            let mut p = 0;
            let mut best = self.ab[j * self.ldab + kv].abs();
            for i in 1..=km {
                let v = self.ab[j * self.ldab + kv + i].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            self.piv[j] = j + p;
            if best == 0.0 || !best.is_finite() {
                return Err(LinearError::Singular(format!("band pivot {j} is zero")));
            }
            ju = ju.max((j + ku + p).min(n - 1));
            if p != 0 {
                // swap rows j and j+p in columns j..=ju
                for c in j..=ju {
                    let a = self.idx(j, c);
                    let b = self.idx(j + p, c);
                    self.ab.swap(a, b);
                }
            }
            if km > 0 {
                let d = self.ab[j * self.ldab + kv];
                for i in 1..=km {
                    self.ab[j * self.ldab + kv + i] /= d;
                }
                for c in (j + 1)..=ju {
                    let u = self.ab[self.idx(j, c)];
                    if u != 0.0 {
                        for i in 1..=km {
                            let l = self.ab[j * self.ldab + kv + i];
                            let k = self.idx(j + i, c);
                            self.ab[k] -= l * u;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Solve `A x = b` in place with the factors.
    fn solve(&self, x: &mut [f64]) {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let kv = ku + kl;
        // forward: apply row interchanges and L
        for j in 0..n {
            let p = self.piv[j];
            if p != j {
                x.swap(j, p);
            }
            let km = kl.min(n - 1 - j);
            let xj = x[j];
            if xj != 0.0 {
                for i in 1..=km {
                    x[j + i] -= self.ab[j * self.ldab + kv + i] * xj;
                }
            }
        }
        // backward: U has bandwidth kl + ku
        for j in (0..n).rev() {
            x[j] /= self.ab[j * self.ldab + kv];
            let xj = x[j];
            if xj != 0.0 {
                let top = j.saturating_sub(kv);
                for i in top..j {
                    x[i] -= self.ab[self.idx(i, j)] * xj;
                }
            }
        }
    }
}

/// The bordered block-band solver.
#[derive(Debug, Clone)]
pub struct BorderedLu {
    n: usize,
    bands: Vec<Band>,
    /// Global index of each border unknown.
    border: Vec<usize>,
    /// Border-border block, row-major `m x m`.
    d: Vec<f64>,
    /// Schur complement and its LU factors, row-major.
    s: Vec<f64>,
    /// Row interchanges of the Schur LU.
    spiv: Vec<usize>,
    locs: Vec<Loc>,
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
            for i in r.clone() {
                if i >= n || band_of[i] != usize::MAX {
                    return Err(LinearError::Symbolic(format!(
                        "band {b} overlaps or is out of range"
                    )));
                }
                band_of[i] = b;
            }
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
        let mut kl = vec![0usize; bands.len()];
        let mut ku = vec![0usize; bands.len()];
        let mut bcols: Vec<Vec<usize>> = vec![Vec::new(); bands.len()];
        let mut crows: Vec<Vec<usize>> = vec![Vec::new(); bands.len()];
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
                }
                (br, usize::MAX) if br != usize::MAX => bcols[br].push(border_pos[c]),
                (usize::MAX, bc) if bc != usize::MAX => crows[bc].push(border_pos[r]),
                _ => {}
            }
        }
        let mut bs = Vec::with_capacity(bands.len());
        for (b, r) in bands.iter().enumerate() {
            let len = r.len();
            bcols[b].sort_unstable();
            bcols[b].dedup();
            crows[b].sort_unstable();
            crows[b].dedup();
            let ldab = 2 * kl[b] + ku[b] + 1;
            bs.push(Band {
                start: r.start,
                n: len,
                kl: kl[b],
                ku: ku[b],
                ldab,
                ab: vec![0.0; ldab * len],
                piv: vec![0; len],
                w: vec![0.0; len * bcols[b].len()],
                c: vec![0.0; m * len],
                bcols: std::mem::take(&mut bcols[b]),
                crows: std::mem::take(&mut crows[b]),
            });
        }
        let locs = entries
            .iter()
            .map(|&(r, c)| match (band_of[r], band_of[c]) {
                (br, bc) if br != usize::MAX && bc != usize::MAX => {
                    Loc::Band(br, r - bs[br].start, c - bs[br].start)
                }
                (br, usize::MAX) if br != usize::MAX => {
                    let k = bs[br].bcols.binary_search(&border_pos[c]).unwrap_or(0);
                    Loc::B(br, r - bs[br].start, k)
                }
                (usize::MAX, bc) if bc != usize::MAX => Loc::C(bc, border_pos[r], c - bs[bc].start),
                _ => Loc::D(border_pos[r], border_pos[c]),
            })
            .collect();
        Ok(Self {
            n,
            bands: bs,
            border,
            d: vec![0.0; m * m],
            s: vec![0.0; m * m],
            spiv: vec![0; m],
            locs,
            rs: vec![0.0; m],
        })
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Zero the values and return a sink replaying the recorded sequence.
    pub fn writer(&mut self) -> BorderedWriter<'_> {
        for b in &mut self.bands {
            b.ab.iter_mut().for_each(|v| *v = 0.0);
            b.w.iter_mut().for_each(|v| *v = 0.0);
            b.c.iter_mut().for_each(|v| *v = 0.0);
        }
        self.d.iter_mut().for_each(|v| *v = 0.0);
        BorderedWriter {
            lu: self,
            cursor: 0,
        }
    }

    /// Scale to `diag(1/row_scale) J diag(col_scale)`.
    pub fn scale(&mut self, row_scale: &[f64], col_scale: &[f64]) {
        let m = self.border.len();
        for bi in 0..self.bands.len() {
            let start = self.bands[bi].start;
            let border = &self.border;
            let b = &mut self.bands[bi];
            for j in 0..b.n {
                for i in j.saturating_sub(b.ku)..(j + b.kl + 1).min(b.n) {
                    let k = b.idx(i, j);
                    b.ab[k] *= col_scale[start + j] / row_scale[start + i];
                }
            }
            for (k, &bc) in b.bcols.iter().enumerate() {
                let cs = col_scale[border[bc]];
                for i in 0..b.n {
                    b.w[k * b.n + i] *= cs / row_scale[start + i];
                }
            }
            for &r in &b.crows {
                let rsc = row_scale[border[r]];
                for j in 0..b.n {
                    b.c[r * b.n + j] *= col_scale[start + j] / rsc;
                }
            }
        }
        for r in 0..m {
            for c in 0..m {
                self.d[r * m + c] *= col_scale[self.border[c]] / row_scale[self.border[r]];
            }
        }
    }

    /// Factorise: bands, `W = A^-1 B`, and the dense Schur complement.
    pub fn factorise(&mut self) -> Result<(), LinearError> {
        let m = self.border.len();
        self.s.copy_from_slice(&self.d);
        for b in &mut self.bands {
            b.factorise()?;
            let n = b.n;
            let mut w = std::mem::take(&mut b.w);
            for k in 0..b.bcols.len() {
                b.solve(&mut w[k * n..(k + 1) * n]);
            }
            b.w = w;
            // S -= C W on the non-zero rows of C and columns bcols
            for &r in &b.crows {
                let crow = &b.c[r * n..(r + 1) * n];
                for (k, &bc) in b.bcols.iter().enumerate() {
                    let wk = &b.w[k * n..(k + 1) * n];
                    let dot: f64 = crow.iter().zip(wk).map(|(a, b)| a * b).sum();
                    self.s[r * m + bc] -= dot;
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
        for b in &self.bands {
            let xb = &mut x[b.start..b.start + b.n];
            b.solve(xb);
            for &r in &b.crows {
                let crow = &b.c[r * b.n..(r + 1) * b.n];
                self.rs[r] -= crow.iter().zip(xb.iter()).map(|(a, v)| a * v).sum::<f64>();
            }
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
            let xb = &mut x[b.start..b.start + b.n];
            for (k, &bc) in b.bcols.iter().enumerate() {
                let v = self.rs[bc];
                if v != 0.0 {
                    let wk = &b.w[k * b.n..(k + 1) * b.n];
                    for (xi, wi) in xb.iter_mut().zip(wk) {
                        *xi -= wi * v;
                    }
                }
            }
        }
        for (k, &g) in self.border.iter().enumerate() {
            x[g] = self.rs[k];
        }
        if x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(LinearError::NonFinite)
        }
    }
}

/// Replays values into the bordered storage.
pub struct BorderedWriter<'a> {
    lu: &'a mut BorderedLu,
    cursor: usize,
}

impl Sink for BorderedWriter<'_> {
    #[inline]
    fn add(&mut self, _row: usize, _col: usize, value: f64) {
        let m = self.lu.border.len();
        match self.lu.locs[self.cursor] {
            Loc::Band(b, i, j) => {
                let band = &mut self.lu.bands[b];
                let k = band.idx(i, j);
                band.ab[k] += value;
            }
            Loc::B(b, i, k) => {
                let band = &mut self.lu.bands[b];
                band.w[k * band.n + i] += value;
            }
            Loc::C(b, r, j) => {
                let band = &mut self.lu.bands[b];
                band.c[r * band.n + j] += value;
            }
            Loc::D(r, c) => self.lu.d[r * m + c] += value,
        }
        self.cursor += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::assembly::DenseSink;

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

    #[test]
    fn solves_a_bordered_band_system_like_a_dense_solver() {
        // two bands of 12 (bandwidth 3, with zero diagonals that need pivoting) and a
        // border of 4; dense reference by Gaussian elimination
        let n = 28;
        let bands: [Range<usize>; 2] = [0..12, 12..24];
        let mut rng = Lcg(3);
        let mut entries = Vec::new();
        let mut values = Vec::new();
        for b in &bands {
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
        for r in 24..28 {
            for c in 24..28 {
                entries.push((r, c));
                // no diagonal boost: the Schur complement needs row interchanges
                values.push(rng.next());
            }
        }
        let mut lu = BorderedLu::new(n, &bands, &entries).unwrap();
        let mut dense = DenseSink::new(n);
        {
            let mut w = lu.writer();
            for (&(r, c), &v) in entries.iter().zip(&values) {
                w.add(r, c, v);
                dense.add(r, c, v);
            }
        }
        // scaled: diag(1/rs) J diag(cs)
        let rs: Vec<f64> = (0..n).map(|i| 10f64.powi((i % 7) as i32 - 3)).collect();
        let cs: Vec<f64> = (0..n).map(|i| 10f64.powi((i % 5) as i32 - 2)).collect();
        lu.scale(&rs, &cs);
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
    }

    #[test]
    fn coupling_between_bands_is_refused() {
        let r = BorderedLu::new(4, &[0..2, 2..4], &[(0, 0), (0, 3)]);
        assert!(r.is_err());
    }
}
