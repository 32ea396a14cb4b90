//! The sparse KKT core: the symmetric indefinite primal-dual system
//!
//! ```text
//! K = [ H + D_p + δ_w I      Aᵀ      ]
//!     [        A          D_d − δ_c I ]
//! ```
//!
//! with `n` primal and `m` dual (constraint) rows, assembled in compressed sparse
//! column form (lower triangle) on a pattern fixed at construction, factorized by
//! LDLᵀ and checked for the inertia `(n, m, 0)`.
//!
//! # Backends
//! * **sparse** — faer's simplicial/supernodal LDLᵀ with an AMD ordering in which
//!   each constraint row waits until its pivot is guaranteed non-zero (see
//!   `kkt_ordering`: an inequality row only for its slack, dense primal columns
//!   such as a free duration last); a zero pivot is re-checked once on the
//!   conservative ordering (every row after all its primal neighbours). The
//!   symbolic analysis is done once in [`KktSystem::new`] (that of the
//!   conservative ordering on its first use), on the matrix already in
//!   elimination order: every factorization scatters the values through a map
//!   fixed at construction into the triangle faer's numeric factorization reads,
//!   so faer neither permutes nor transposes the matrix each time; every
//!   [`KktSystem::factor`] is a numeric factorization on the same pattern into
//!   preallocated factor values and a preallocated scratch [`MemBuffer`]. The
//!   inertia is read from the diagonal factor `D`.
//! * **dense** — for small systems (`dim ≤ dense_threshold`) faer's blocked dense
//!   LDLᵀ without pivoting of the same matrix (same inertia semantics), which avoids
//!   the fixed cost of the sparse machinery.
//! * **condensed** (opt-in, [`KktBackend::Condensed`]) — inequality rows with private
//!   slacks eliminated together with their slacks; the reduced system over the other
//!   unknowns is factorized by one of the backends above and the inertia of the full
//!   matrix follows from the eliminated pivots' known signs.
//!
//! Neither backend pivots across the primal/dual blocks, so a zero pivot is
//! reported as a singular matrix (a zero eigenvalue in [`Inertia`]); the caller
//! corrects it with `δ_c > 0`, which makes the matrix quasi-definite once `δ_w` is
//! large enough.
//!
//! # Active constraint subsets
//! [`KktSystem::set_active_rows`] selects a subset `a` of constraint rows, giving
//! `[H Aₐᵀ; Aₐ 0]` (plus regularization). Rows outside the subset are decoupled in
//! place: their Jacobian values are left out of the assembly and their diagonal is
//! set to `−1`, so they contribute `Δλᵢ = −rhsᵢ` and one negative eigenvalue each.
//! When the subset changes, **everything is reused**: the CSC pattern, the entry
//! maps from the problem's Hessian/Jacobian structure to CSC positions, the
//! symbolic factorization (ordering and elimination tree), the factor value
//! storage and the scratch memory. Only the numeric factorization is redone. The
//! price is that the fill of the full pattern is paid for every subset.
//!
//! ```
//! use bahn_nlp::kkt::{KktSystem, KktBackend};
//! // H = diag(2, 2), A = [1 1], one equality row.
//! let mut k = KktSystem::new(2, 1, &[(0, 0), (1, 1)], &[(0, 0), (0, 1)], KktBackend::Sparse).unwrap();
//! k.assemble(&[2.0, 2.0], &[1.0, 1.0], &[0.0, 0.0]);
//! let inertia = k.factor(0.0, 0.0);
//! assert_eq!((inertia.positive, inertia.negative, inertia.zero), (2, 1, 0));
//! let mut rhs = [2.0, 4.0, 1.0]; // [-grad; -c] of min (x-1)²+(y-2)² s.t. x+y=1 at 0
//! k.solve(&mut rhs, 5);
//! assert!((rhs[0] - 0.0).abs() < 1e-12 && (rhs[1] - 1.0).abs() < 1e-12);
//! ```

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky, supernodal::SupernodalLdltRef,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::NlpError;

/// Which factorization backend a [`KktSystem`] uses.
///
/// ```
/// use bahn_nlp::kkt::KktBackend;
/// assert_ne!(KktBackend::Dense, KktBackend::Sparse);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KktBackend {
    /// Dense in-place LDLᵀ (small systems).
    Dense,
    /// faer sparse LDLᵀ with AMD ordering; faer chooses simplicial or supernodal
    /// by its flop-ratio heuristic.
    Sparse,
    /// faer sparse LDLᵀ, supernodal factorization forced (large, denser systems).
    SparseSupernodal,
    /// Slack condensation: every constraint row with a private slack column (a primal
    /// variable with no Hessian coupling whose only Jacobian entry is in that row) is
    /// eliminated together with its slack, leaving
    /// `H + D + Σ_r a_rᵀ a_r / (c_r²/d_r − e_r)` over the other primal variables and the
    /// remaining rows, factorized dense (up to 150 unknowns) or sparse. Same matrix, same
    /// inertia (the eliminated pivots are `d_r > 0` and `e_r − c_r²/d_r < 0`), far smaller
    /// factorizations for problems with few variables and many inequality rows.
    ///
    /// Opt-in, not a default: near an interior-point solution the active rows carry weights
    /// of the order of their barrier terms `Σ_s`, so the reduced matrix becomes
    /// ill-conditioned. On the SCARA4 conveyor grid it gives the same optima and a 15 %
    /// faster motor-torque solve, but one case (Δx = 0.65) took 882 iterations instead of 66.
    Condensed,
}

/// Inertia of the last factorized matrix: numbers of positive, negative and zero
/// pivots of `D`.
///
/// ```
/// let i = bahn_nlp::kkt::Inertia { positive: 3, negative: 1, zero: 0 };
/// assert!(i.is_correct(3, 1));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Inertia {
    /// Positive pivots.
    pub positive: usize,
    /// Negative pivots.
    pub negative: usize,
    /// Zero (or numerically zero) pivots; a non-zero count means singular.
    pub zero: usize,
}

impl Inertia {
    /// `true` when the inertia is `(n, m, 0)`.
    ///
    /// ```
    /// let i = bahn_nlp::kkt::Inertia { positive: 2, negative: 2, zero: 0 };
    /// assert!(!i.is_correct(3, 1));
    /// ```
    pub fn is_correct(&self, n: usize, m: usize) -> bool {
        self.positive == n && self.negative == m && self.zero == 0
    }
}

struct SparseLdlt {
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    /// Elimination order (original index of each pivot) for mapping D to rows.
    order: Vec<usize>,
    /// The matrix in elimination order, in the triangle faer's numeric
    /// factorization reads (upper for simplicial, lower for supernodal), so that
    /// faer neither permutes nor transposes it on every factorization: its
    /// pattern and, per entry of the KKT pattern, the position it is scattered to.
    pattern: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
    scatter: Vec<usize>,
    /// Triangle of the stored matrix.
    side: Side,
    /// Right-hand sides in elimination order (`SOLVE_BLOCK` columns).
    permuted: Vec<f64>,
    /// Per constraint row, the private column (an inequality row's slack) it is
    /// eliminated after, if the ordering placed it so ([`kkt_ordering`]).
    private: Vec<usize>,
}

/// The pattern of the symmetric matrix with lower-triangle CSC pattern
/// `(col_ptr, row_idx)` after the symmetric permutation `inv` (new index of each
/// old one), stored as the `side` triangle with sorted rows, and the position in
/// it of every original entry.
fn permuted_triangle(
    col_ptr: &[usize],
    row_idx: &[usize],
    inv: &[usize],
    side: Side,
) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let dim = col_ptr.len() - 1;
    let nnz = row_idx.len();
    // (new column, new row) of each original entry
    let place = |k: usize, j: usize| {
        let (a, b) = (inv[row_idx[k]], inv[j]);
        let (lo, hi) = (a.min(b), a.max(b));
        match side {
            Side::Upper => (hi, lo),
            Side::Lower => (lo, hi),
        }
    };
    let mut counts = vec![0usize; dim + 1];
    for j in 0..dim {
        for k in col_ptr[j]..col_ptr[j + 1] {
            counts[place(k, j).0 + 1] += 1;
        }
    }
    for j in 0..dim {
        counts[j + 1] += counts[j];
    }
    let new_ptr = counts.clone();
    let mut entries: Vec<(usize, usize)> = vec![(0, 0); nnz]; // (row, original k)
    for j in 0..dim {
        for k in col_ptr[j]..col_ptr[j + 1] {
            let (c, r) = place(k, j);
            entries[counts[c]] = (r, k);
            counts[c] += 1;
        }
    }
    let mut new_row = vec![0; nnz];
    let mut scatter = vec![0; nnz];
    for c in 0..dim {
        let col = &mut entries[new_ptr[c]..new_ptr[c + 1]];
        col.sort_unstable();
        for (off, &(r, k)) in col.iter().enumerate() {
            new_row[new_ptr[c] + off] = r;
            scatter[k] = new_ptr[c] + off;
        }
    }
    (new_ptr, new_row, scatter)
}

impl SparseLdlt {
    /// Ordering ([`kkt_ordering`]) and symbolic analysis on the KKT pattern.
    fn new(
        n: usize,
        m: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        relaxed: bool,
        threshold: SupernodalThreshold,
    ) -> Result<Self, NlpError> {
        let dim = n + m;
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: threshold,
            ..Default::default()
        };
        let KktOrdering {
            forward: fwd,
            inverse: inv,
            private,
        } = kkt_ordering(n, m, col_ptr, row_idx, relaxed)?;
        // symbolic analysis of the permuted upper triangle (identity ordering:
        // the matrix is handed over already in elimination order)
        let (up_ptr, up_row, up_scatter) = permuted_triangle(col_ptr, row_idx, &inv, Side::Upper);
        let pattern = SymbolicSparseColMatRef::new_checked(dim, dim, &up_ptr, None, &up_row);
        let symbolic =
            factorize_symbolic_cholesky(pattern, Side::Upper, SymmetricOrdering::Identity, params)
                .map_err(|e| NlpError::Factorization(format!("symbolic analysis: {e:?}")))?;
        let (side, col_ptr, row_idx, scatter) = match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(_) => (Side::Upper, up_ptr, up_row, up_scatter),
            SymbolicCholeskyRaw::Supernodal(_) => {
                let (p, r, s) = permuted_triangle(col_ptr, row_idx, &inv, Side::Lower);
                (Side::Lower, p, r, s)
            }
        };
        let req = StackReq::or(
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(SOLVE_BLOCK, Par::Seq),
        );
        let l_values = vec![0.0; symbolic.len_val()];
        let nnz = row_idx.len();
        Ok(SparseLdlt {
            symbolic,
            l_values,
            mem: MemBuffer::new(req),
            order: fwd,
            pattern: SymbolicSparseColMat::new_checked(dim, dim, col_ptr, None, row_idx),
            values: vec![0.0; nnz],
            scatter,
            side,
            permuted: vec![0.0; SOLVE_BLOCK * dim],
            private,
        })
    }

    /// Numeric LDLᵀ of the KKT matrix with values `values` (on the KKT pattern)
    /// into `l_values`, the pivots (elimination order) into `d`; `false` on a
    /// failed factorization.
    fn factor(&mut self, values: &[f64], d: &mut [f64]) -> bool {
        for (&v, &k) in values.iter().zip(&self.scatter) {
            self.values[k] = v;
        }
        let mat = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        let stack = MemStack::new(&mut self.mem);
        let res = self.symbolic.factorize_numeric_ldlt(
            &mut self.l_values,
            mat,
            self.side,
            LdltRegularization::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        if res.is_err() {
            return false;
        }
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                let cp = s.col_ptr();
                for (j, dj) in d.iter_mut().enumerate() {
                    *dj = self.l_values[cp[j]];
                }
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let lr = SupernodalLdltRef::new(s, &self.l_values);
                for k in 0..s.n_supernodes() {
                    let sn = lr.supernode(k);
                    let start = sn.start();
                    let v = sn.val();
                    for c in 0..v.ncols() {
                        d[start + c] = v[(c, c)];
                    }
                }
            }
        }
        true
    }

    /// x ← K⁻¹ x for `ncols ≤ SOLVE_BLOCK` columns of length `dim`
    /// (column-major), permuted into and out of elimination order here.
    fn solve_columns(&mut self, x: &mut [f64], dim: usize, ncols: usize) {
        let p = &mut self.permuted[..dim * ncols];
        for c in 0..ncols {
            let (xc, pc) = (&x[c * dim..(c + 1) * dim], &mut p[c * dim..(c + 1) * dim]);
            for (pi, &o) in pc.iter_mut().zip(&self.order) {
                *pi = xc[o];
            }
        }
        let stack = MemStack::new(&mut self.mem);
        let ldlt = LdltRef::new(&self.symbolic, &self.l_values);
        let rhs = MatMut::from_column_major_slice_mut(p, dim, ncols);
        ldlt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
        for c in 0..ncols {
            let (xc, pc) = (&mut x[c * dim..(c + 1) * dim], &p[c * dim..(c + 1) * dim]);
            for (&pi, &o) in pc.iter().zip(&self.order) {
                xc[o] = pi;
            }
        }
    }
}

/// The sparse backend: the factorization on the relaxed ordering
/// ([`kkt_ordering`]) and, only when that ordering differs from the conservative
/// one, the conservative factorization as a fallback for zero pivots, built on
/// first use.
struct SparseBackend {
    fast: SparseLdlt,
    /// The relaxed and the conservative orderings differ.
    has_fallback: bool,
    threshold: SupernodalThreshold,
    conservative: Option<SparseLdlt>,
    /// The conservative factorization is in use (a zero pivot of the fast ordering
    /// was spurious once): all later factorizations use it.
    use_conservative: bool,
    /// The last factorization is in `conservative`.
    last_conservative: bool,
}

impl SparseBackend {
    fn active(&mut self) -> &mut SparseLdlt {
        match (&mut self.conservative, self.last_conservative) {
            (Some(c), true) => c,
            _ => &mut self.fast,
        }
    }
}

struct DenseLdlt {
    a: Vec<f64>,
    /// Scratch of faer's blocked dense LDLᵀ.
    mem: MemBuffer,
}

impl DenseLdlt {
    fn new(dim: usize) -> Self {
        let req = faer::linalg::cholesky::ldlt::factor::cholesky_in_place_scratch::<f64>(
            dim,
            Par::Seq,
            Default::default(),
        );
        DenseLdlt {
            a: vec![0.0; dim * dim],
            mem: MemBuffer::new(req),
        }
    }
}

enum Backend {
    Dense(DenseLdlt),
    Sparse(Box<SparseBackend>),
    Condensed(Box<Condensed>),
}

/// One eliminated row: its slack column and the positions (in the full value array) of its
/// slack coefficient, its diagonal, and its entries on kept primal columns.
#[derive(Debug)]
struct CondensedRow {
    row: usize,
    slack: usize,
    slack_pos: usize,
    /// `(kept primal index in the reduced system, full value position)`.
    entries: Vec<(usize, usize)>,
}

/// The slack-condensed system (see [`KktBackend::Condensed`]).
#[derive(Debug)]
struct Condensed {
    /// Full index of each reduced unknown: kept primal variables, then kept rows.
    keep: Vec<usize>,
    rows: Vec<CondensedRow>,
    inner: KktSystem,
    /// Reduced Hessian values (one per entry of the reduced pattern): direct copies
    /// `(full position, inner index)` ...
    hess_copy: Vec<(usize, usize)>,
    /// ... plus the products of every eliminated row's entries `a ≥ b`, in row order, at
    /// these inner indices.
    prod_index: Vec<u32>,
    /// Values of one row's entries.
    row_values: Vec<f64>,
    /// Reduced Jacobian values `(full position, inner index)`.
    jac_copy: Vec<(usize, usize)>,
    hv: Vec<f64>,
    jv: Vec<f64>,
    zeros: Vec<f64>,
    /// Per eliminated row: slack pivot `d`, coefficient `c`, condensed pivot `e' = e − c²/d`.
    d: Vec<f64>,
    c: Vec<f64>,
    e: Vec<f64>,
    x: Vec<f64>,
}

impl Condensed {
    /// Builds the condensation from the full pattern; `None` when no row can be eliminated.
    fn new(
        n: usize,
        m: usize,
        hess: &[(usize, usize)],
        jac: &[(usize, usize)],
        find: &dyn Fn(usize, usize) -> usize,
    ) -> Result<Option<Self>, NlpError> {
        let mut hess_off = vec![0usize; n];
        for &(r, c) in hess {
            if r != c {
                hess_off[r] += 1;
                hess_off[c] += 1;
            }
        }
        let mut jac_sorted: Vec<(usize, usize)> = jac.to_vec();
        jac_sorted.sort_unstable();
        jac_sorted.dedup();
        let mut col_count = vec![0usize; n];
        for &(_, c) in &jac_sorted {
            col_count[c] += 1;
        }
        // A row's private slack: a column without Hessian coupling and with one entry.
        let mut slack_of_row = vec![usize::MAX; m];
        let mut private = vec![0usize; m];
        for &(r, c) in &jac_sorted {
            if hess_off[c] == 0 && col_count[c] == 1 {
                private[r] += 1;
                slack_of_row[r] = c;
            }
        }
        let mut is_slack = vec![false; n];
        let mut condensed_row = vec![false; m];
        for r in 0..m {
            if private[r] == 1 {
                condensed_row[r] = true;
                is_slack[slack_of_row[r]] = true;
            }
        }
        if !condensed_row.iter().any(|&b| b) {
            return Ok(None);
        }
        let mut reduced = vec![usize::MAX; n + m];
        let mut keep = Vec::new();
        for j in 0..n {
            if !is_slack[j] {
                reduced[j] = keep.len();
                keep.push(j);
            }
        }
        let nr = keep.len();
        for r in 0..m {
            if !condensed_row[r] {
                reduced[n + r] = keep.len();
                keep.push(n + r);
            }
        }
        let mr = keep.len() - nr;
        // Reduced structure: the kept Hessian pattern (diagonal always) and the pattern of
        // the eliminated rows' products, merged into one entry per pair.
        let mut rows: Vec<CondensedRow> = Vec::new();
        let mut row_index = vec![usize::MAX; m];
        for r in 0..m {
            if condensed_row[r] {
                row_index[r] = rows.len();
                rows.push(CondensedRow {
                    row: r,
                    slack: slack_of_row[r],
                    slack_pos: find(n + r, slack_of_row[r]),
                    entries: Vec::new(),
                });
            }
        }
        let mut ijac = Vec::new();
        let mut jac_copy = Vec::new();
        for &(r, c) in &jac_sorted {
            if condensed_row[r] {
                if c != slack_of_row[r] {
                    rows[row_index[r]]
                        .entries
                        .push((reduced[c], find(n + r, c)));
                }
            } else {
                jac_copy.push((find(n + r, c), ijac.len()));
                ijac.push((reduced[n + r] - nr, reduced[c]));
            }
        }
        let lower = |a: usize, b: usize| if a >= b { (a, b) } else { (b, a) };
        let mut ihess: Vec<(usize, usize)> = (0..nr).map(|j| (j, j)).collect();
        for &(r, c) in hess {
            if r != c && !is_slack[r] && !is_slack[c] {
                ihess.push(lower(reduced[r], reduced[c]));
            }
        }
        for row in &rows {
            for a in 0..row.entries.len() {
                for b in 0..=a {
                    ihess.push(lower(row.entries[a].0, row.entries[b].0));
                }
            }
        }
        ihess.sort_unstable();
        ihess.dedup();
        let index_of = |pair: (usize, usize)| -> usize {
            ihess
                .binary_search(&pair)
                .expect("pair in the reduced pattern")
        };
        let mut hess_copy = Vec::new();
        for j in 0..nr {
            hess_copy.push((find(keep[j], keep[j]), index_of((j, j))));
        }
        let mut seen = std::collections::BTreeSet::new();
        for &(r, c) in hess {
            if r != c && !is_slack[r] && !is_slack[c] {
                let (a, b) = lower(r, c);
                if seen.insert((a, b)) {
                    hess_copy.push((find(a, b), index_of(lower(reduced[a], reduced[b]))));
                }
            }
        }
        let mut prod_index = Vec::new();
        let mut longest = 0;
        for row in &rows {
            longest = longest.max(row.entries.len());
            for a in 0..row.entries.len() {
                for b in 0..=a {
                    let i = index_of(lower(row.entries[a].0, row.entries[b].0));
                    prod_index.push(u32::try_from(i).map_err(|_| NlpError::InvalidSetting {
                        name: "linear_solver (condensed KKT pattern entries)",
                        value: i as f64,
                        reason: "at most 2³² reduced entries",
                    })?);
                }
            }
        }
        let backend = if nr + mr <= 150 {
            KktBackend::Dense
        } else {
            KktBackend::Sparse
        };
        let inner = KktSystem::new(nr, mr, &ihess, &ijac, backend)?;
        let nrows = rows.len();
        Ok(Some(Condensed {
            hv: vec![0.0; ihess.len()],
            jv: vec![0.0; ijac.len()],
            zeros: vec![0.0; nr],
            keep,
            rows,
            inner,
            hess_copy,
            prod_index,
            row_values: vec![0.0; longest],
            jac_copy,
            d: vec![0.0; nrows],
            c: vec![0.0; nrows],
            e: vec![0.0; nrows],
            x: vec![0.0; nr + mr],
        }))
    }

    /// Eliminates and factorizes; `values` and `diag_pos` are those of the full matrix with
    /// its regularized diagonal.
    fn factor(&mut self, n: usize, values: &[f64], diag_pos: &[usize], delta_c: f64) -> Inertia {
        let failed = Inertia {
            zero: 1,
            ..Default::default()
        };
        for (k, row) in self.rows.iter().enumerate() {
            let d = values[diag_pos[row.slack]];
            let c = values[row.slack_pos];
            let e = values[diag_pos[n + row.row]] - c * c / d;
            if !(d > 0.0) || !(e < 0.0) || !e.is_finite() {
                return failed;
            }
            self.d[k] = d;
            self.c[k] = c;
            self.e[k] = e;
        }
        self.hv.fill(0.0);
        for &(p, i) in &self.hess_copy {
            self.hv[i] = values[p];
        }
        let mut q = 0;
        for (k, row) in self.rows.iter().enumerate() {
            let len = row.entries.len();
            let v = &mut self.row_values[..len];
            for (x, &(_, pos)) in v.iter_mut().zip(&row.entries) {
                *x = values[pos];
            }
            let t = -1.0 / self.e[k];
            for a in 0..len {
                let ta = t * v[a];
                for b in 0..=a {
                    self.hv[self.prod_index[q] as usize] += ta * v[b];
                    q += 1;
                }
            }
        }
        for &(p, i) in &self.jac_copy {
            self.jv[i] = values[p];
        }
        self.inner.assemble(&self.hv, &self.jv, &self.zeros);
        let inner = self.inner.factor(0.0, delta_c);
        if inner.zero > 0 {
            return inner;
        }
        Inertia {
            positive: inner.positive + self.rows.len(),
            negative: inner.negative + self.rows.len(),
            zero: 0,
        }
    }

    /// `x ← K⁻¹ x` for one full-length column.
    fn solve(&mut self, n: usize, values: &[f64], x: &mut [f64]) {
        // b'_r = b_r − c b_s / d, and the reduced right-hand side.
        for (k, &full) in self.keep.iter().enumerate() {
            self.x[k] = x[full];
        }
        for (k, row) in self.rows.iter().enumerate() {
            let b = x[n + row.row] - self.c[k] * x[row.slack] / self.d[k];
            x[n + row.row] = b;
            let t = b / self.e[k];
            for &(p, pos) in &row.entries {
                self.x[p] -= values[pos] * t;
            }
        }
        self.inner.solve_raw(&mut self.x);
        for (k, &full) in self.keep.iter().enumerate() {
            x[full] = self.x[k];
        }
        for (k, row) in self.rows.iter().enumerate() {
            let mut aw = 0.0;
            for &(p, pos) in &row.entries {
                aw += values[pos] * self.x[p];
            }
            let lam = (x[n + row.row] - aw) / self.e[k];
            x[n + row.row] = lam;
            x[row.slack] = (x[row.slack] - self.c[k] * lam) / self.d[k];
        }
    }
}

/// A KKT matrix with a fixed pattern and its factorization. See the
/// [module documentation](self).
///
/// ```
/// use bahn_nlp::kkt::{KktSystem, KktBackend};
/// let k = KktSystem::new(1, 0, &[(0, 0)], &[], KktBackend::Dense).unwrap();
/// assert_eq!(k.dim(), 1);
/// ```
pub struct KktSystem {
    n: usize,
    m: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    hess_pos: Vec<usize>,
    jac_pos: Vec<usize>,
    jac_row: Vec<usize>,
    diag_pos: Vec<usize>,
    base_diag: Vec<f64>,
    active: Vec<bool>,
    d: Vec<f64>,
    /// The lower pattern transposed: positions of the entries of each row
    /// (for [`RowScale`]).
    row_ptr: Vec<usize>,
    row_pos: Vec<usize>,
    /// The column of each entry of `row_pos`.
    row_col: Vec<usize>,
    /// Also count a constraint row's pivot as zero when it is tiny against the size of
    /// the terms its elimination subtracts ([`RowScale::cancellation`]).
    cancellation_test: bool,
    backend: Backend,
    inertia: Inertia,
    factored_ok: bool,
    rhs0: Vec<f64>,
    resid: Vec<f64>,
    corr: Vec<f64>,
    /// The solution before the last refinement correction (taken back when it did worse).
    prev: Vec<f64>,
}

impl core::fmt::Debug for KktSystem {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("KktSystem")
            .field("n", &self.n)
            .field("m", &self.m)
            .field("nnz", &self.row_idx.len())
            .field("dense", &matches!(self.backend, Backend::Dense(_)))
            .finish()
    }
}

/// A primal column is *dense* (AMD's criterion) when its degree in the symmetric
/// pattern exceeds `max(16, 10 √dim)`, e.g. a free duration variable that appears
/// in every constraint row.
fn degrees_and_dense_columns(
    n: usize,
    dim: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
) -> (Vec<usize>, Vec<bool>) {
    let mut deg = vec![0usize; dim];
    for j in 0..dim {
        for &r in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
            if r != j {
                deg[r] += 1;
                deg[j] += 1;
            }
        }
    }
    let limit = 16.0_f64.max(10.0 * (dim as f64).sqrt());
    let dense = (0..n).map(|j| deg[j] as f64 > limit).collect();
    (deg, dense)
}

/// An elimination order of [`kkt_ordering`].
struct KktOrdering {
    /// Original index of each pivot.
    forward: Vec<usize>,
    /// Pivot position of each original index.
    inverse: Vec<usize>,
    /// Per constraint row, the private column it waits for (`usize::MAX`: none,
    /// and always in the conservative order).
    private: Vec<usize>,
}

/// The elimination order: AMD on the full pattern with the constraint rows held
/// back. faer's sparse LDLᵀ does not pivot, so a row must not be eliminated
/// before its pivot is guaranteed non-zero.
///
/// *Conservative* (`relaxed == false`): every constraint row is moved to just
/// after the last of its primal neighbours. The pivot of a constraint row is then
/// a pivot of the Schur complement `−A_P (H_PP)⁻¹ A_Pᵀ` over the eliminated primal
/// set P, which is non-zero when `H_PP` is definite and the rows restricted to P
/// are linearly independent (moving a row only after the *first* neighbour is not
/// enough: two rows sharing one eliminated variable give an exactly zero pivot).
/// A primal column that appears in every row (a free duration) is eliminated late
/// by AMD, so all rows follow it and the constraint block becomes one dense Schur
/// complement.
///
/// *Relaxed*: the same argument with less waiting. A row with a private primal
/// column (no other entry: the slack of an inequality row) waits only for it —
/// the private columns make such rows independent on P whatever else P holds;
/// other rows wait for their non-dense primal neighbours (AMD's criterion,
/// [`degrees_and_dense_columns`]; all neighbours if they are all dense), and the
/// dense primal columns go last. A row that is ready stays at its AMD position.
/// The caller falls back to the conservative order when a relaxed factorization
/// reports a zero pivot.
fn kkt_ordering(
    n: usize,
    m: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
    relaxed: bool,
) -> Result<KktOrdering, NlpError> {
    let dim = n + m;
    let mut fwd = vec![0usize; dim];
    let mut inv = vec![0usize; dim];
    {
        let pattern = SymbolicSparseColMatRef::new_checked(dim, dim, col_ptr, None, row_idx);
        let mut mem = MemBuffer::new(amd::order_maybe_unsorted_scratch::<usize>(
            dim,
            row_idx.len(),
        ));
        let stack = MemStack::new(&mut mem);
        amd::order_maybe_unsorted(&mut fwd, &mut inv, pattern, Default::default(), stack)
            .map_err(|e| NlpError::Factorization(format!("AMD ordering: {e:?}")))?;
    }
    let (deg, dense) = degrees_and_dense_columns(n, dim, col_ptr, row_idx);
    let is_dense = |j: usize| relaxed && dense[j];
    // What each dual node waits for (lower pattern: primal column j holds the rows
    // n + i of the constraints it appears in): a private column (the slack of an
    // inequality row), else its non-dense primal neighbours, else all of them.
    let mut sparse_nb = vec![0usize; m];
    let mut all_nb = vec![0usize; m];
    let mut private = vec![usize::MAX; m];
    for j in 0..n {
        let col = &row_idx[col_ptr[j]..col_ptr[j + 1]];
        for &r in col {
            if r >= n {
                all_nb[r - n] += 1;
                if !is_dense(j) {
                    sparse_nb[r - n] += 1;
                }
            }
        }
        if relaxed && deg[j] == 1 && col.len() == 2 && col[1] >= n {
            let i = col[1] - n;
            if private[i] == usize::MAX || inv[j] < inv[private[i]] {
                private[i] = j;
            }
        }
    }
    let waits_for_dense: Vec<bool> = (0..m)
        .map(|i| private[i] == usize::MAX && sparse_nb[i] == 0)
        .collect();
    let mut remaining: Vec<usize> = (0..m)
        .map(|i| {
            if private[i] != usize::MAX {
                1
            } else if waits_for_dense[i] {
                all_nb[i]
            } else {
                sparse_nb[i]
            }
        })
        .collect();
    // Rows are emitted at their AMD position or, if later, as soon as what they
    // wait for is eliminated.
    let mut reached = vec![!relaxed; m];
    let mut emitted = vec![false; m];
    let mut order = Vec::with_capacity(dim);
    for pass_dense in [false, true] {
        for &v in &fwd {
            if v >= n {
                if !pass_dense {
                    reached[v - n] = true;
                    if remaining[v - n] == 0 && !emitted[v - n] {
                        emitted[v - n] = true;
                        order.push(v);
                    }
                }
                continue;
            }
            if is_dense(v) != pass_dense {
                continue;
            }
            order.push(v);
            for &r in &row_idx[col_ptr[v]..col_ptr[v + 1]] {
                if r < n {
                    continue;
                }
                let i = r - n;
                let counts = if private[i] != usize::MAX {
                    private[i] == v
                } else if pass_dense {
                    waits_for_dense[i]
                } else {
                    true
                };
                if counts {
                    remaining[i] -= 1;
                    if remaining[i] == 0 && (reached[i] || pass_dense) {
                        emitted[i] = true;
                        order.push(r);
                    }
                }
            }
        }
    }
    debug_assert_eq!(order.len(), dim);
    for (i, &v) in order.iter().enumerate() {
        inv[v] = i;
    }
    Ok(KktOrdering {
        forward: order,
        inverse: inv,
        private,
    })
}

/// Right-hand sides per triangular sweep in [`KktSystem::solve_unrefined_columns`]
/// (faer's simplicial solves process four columns per pass over the factor).
const SOLVE_BLOCK: usize = 4;

/// A pivot is numerically zero when it is tiny relative to the largest entry of
/// its row of K.
const ZERO_PIVOT_REL: f64 = 1e-13;
const ZERO_PIVOT_ABS: f64 = 1e-300;

/// x ← (L D Lᵀ)⁻¹ x with the dense unit lower factor `a` (column-major) and pivots `d`.
fn dense_solve(a: &[f64], d: &[f64], x: &mut [f64]) {
    let dim = x.len();
    for j in 0..dim {
        let xj = x[j];
        if xj != 0.0 {
            let col = &a[j * dim..j * dim + dim];
            for i in j + 1..dim {
                x[i] -= col[i] * xj;
            }
        }
    }
    for j in 0..dim {
        x[j] /= d[j];
    }
    for j in (0..dim).rev() {
        let col = &a[j * dim..j * dim + dim];
        let mut s = x[j];
        for i in j + 1..dim {
            s -= col[i] * x[i];
        }
        x[j] = s;
    }
}

/// Inertia from the pivots `d` (elimination order; `order[k]` is the row of pivot
/// `k`, identity when `None`); a failed factorization counts as singular.
/// The scale of a row of `K` for the zero-pivot test: the largest magnitude in
/// the row. Computed only for the rare pivots that are small against the largest
/// entry of the whole matrix (`max_abs`, a bound of every row's scale), from the
/// row's entries in its own column and in earlier columns (`row_ptr`/`row_pos`,
/// the transposed lower pattern).
///
/// A constraint row eliminated right after its private slack `j` (the relaxed
/// ordering, `private`) has the pivot `−1/K_jj` plus contributions of the same sign
/// when the eliminated primal block is positive definite: it cannot vanish, and it
/// is small only because `K_jj = Σ_j` is large (a strongly active inequality near
/// the solution). Its scale is therefore at most `1/|K_jj|`, so that such a pivot is
/// not mistaken for a zero one (see `count_inertia` for when the cap applies). Known
/// limit: nearly dependent rows that are all strongly active (Σ ≳ 1e14) are then
/// eliminated in this condensed-like order and their primal pivots lose accuracy, as in
/// the normal equations; before the cap they fell back to the conservative order and
/// were regularized by the inertia correction.
struct RowScale<'a> {
    values: &'a [f64],
    col_ptr: &'a [usize],
    row_ptr: &'a [usize],
    row_pos: &'a [usize],
    row_col: &'a [usize],
    /// Apply [`RowScale::cancellation`] to constraint rows.
    cancellation_test: bool,
    max_abs: f64,
    /// Primal dimension (rows are the nodes from `n` on).
    n: usize,
    diag_pos: &'a [usize],
    /// Private column of each row (empty: none).
    private: &'a [usize],
}

impl RowScale<'_> {
    fn of(&self, i: usize) -> f64 {
        let col = &self.values[self.col_ptr[i]..self.col_ptr[i + 1]];
        let row = &self.row_pos[self.row_ptr[i]..self.row_ptr[i + 1]];
        col.iter()
            .map(|v| v.abs())
            .chain(row.iter().map(|&k| self.values[k].abs()))
            .fold(0.0, f64::max)
    }

    /// For a constraint row `i`, `Σ_j K_ij²/|K_jj|` over its primal columns with a nonzero
    /// diagonal: the size of the terms that eliminating them subtracts from its pivot
    /// (`a²/h`, where the row's own entries are `a`). The pivot of a row that the rows
    /// before it span is this size times rounding noise, which a test against the row's
    /// entries alone misses when `a²/h` is large (a constraint scaled by 1e6: pivot noise
    /// 2e-4 against the test's 1e-7).
    fn cancellation(&self, i: usize) -> f64 {
        let (a, b) = (self.row_ptr[i], self.row_ptr[i + 1]);
        self.row_pos[a..b]
            .iter()
            .zip(&self.row_col[a..b])
            .filter(|&(_, &j)| j < self.n)
            .map(|(&k, &j)| {
                let h = self.values[self.diag_pos[j]].abs();
                if h > 0.0 {
                    self.values[k] * self.values[k] / h
                } else {
                    0.0
                }
            })
            .sum()
    }

    /// `1/|K_jj|` for a row with the private column `j`, else `None`.
    fn private_floor(&self, i: usize) -> Option<f64> {
        match self.private.get(i.wrapping_sub(self.n)) {
            Some(&j) if i >= self.n && j != usize::MAX => {
                Some(1.0 / self.values[self.diag_pos[j]].abs())
            }
            _ => None,
        }
    }

    /// The same scale without private columns (another ordering's test).
    fn without_private(&self) -> Self {
        RowScale {
            private: &[],
            ..*self
        }
    }
}

fn count_inertia(ok: bool, d: &[f64], order: Option<&[usize]>, scale: &RowScale<'_>) -> Inertia {
    let mut inertia = Inertia::default();
    if !ok {
        inertia.zero = 1;
        return inertia;
    }
    let small = ZERO_PIVOT_ABS.max(ZERO_PIVOT_REL * scale.max_abs);
    // The cap of a private-slack row's scale (see `RowScale`) rests on `|d| ≥ 1/K_jj`,
    // which holds when every earlier pivot has its expected sign (primal positive, rows
    // negative: nothing can cancel): used only then, and only for a negative pivot of at
    // least half that size (less means cancellation, e.g. a duplicated row).
    let mut expected_signs = true;
    for (k, &dj) in d.iter().enumerate() {
        let node = order.map_or(k, |o| o[k]);
        let zero = !dj.is_finite()
            || (dj.abs() <= small && {
                let mut s = scale.of(node);
                if expected_signs
                    && dj < 0.0
                    && let Some(floor) = scale.private_floor(node)
                    && dj.abs() >= 0.5 * floor
                {
                    s = s.min(floor);
                }
                dj.abs() <= ZERO_PIVOT_ABS.max(ZERO_PIVOT_REL * s)
            });
        let zero = zero
            || (scale.cancellation_test
                && node >= scale.n
                && dj.abs() <= ZERO_PIVOT_REL * scale.cancellation(node));
        if zero {
            inertia.zero += 1;
            expected_signs = false;
        } else if dj > 0.0 {
            inertia.positive += 1;
            expected_signs &= node < scale.n;
        } else {
            inertia.negative += 1;
            expected_signs &= node >= scale.n;
        }
    }
    inertia
}

impl KktSystem {
    /// Builds the pattern from the lower-triangular Hessian structure (entries over
    /// `0..n`, mirrored if `row < col`) and the Jacobian structure (`(row in 0..m,
    /// col in 0..n)`), and does the symbolic analysis for the sparse backend.
    /// Duplicate entries are allowed and summed.
    ///
    /// ```
    /// use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// assert!(KktSystem::new(2, 1, &[(5, 0)], &[], KktBackend::Sparse).is_err());
    /// ```
    pub fn new(
        n: usize,
        m: usize,
        hess: &[(usize, usize)],
        jac: &[(usize, usize)],
        backend: KktBackend,
    ) -> Result<Self, NlpError> {
        let dim = n + m;
        crate::problem::check_structure("hessian", hess, n, n)?;
        crate::problem::check_structure("jacobian", jac, m, n)?;
        // Column lists (lower triangle), diagonal always present.
        let mut cols: Vec<Vec<usize>> = (0..dim).map(|j| vec![j]).collect();
        for &(r, c) in hess {
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            cols[c].push(r);
        }
        for &(r, c) in jac {
            cols[c].push(n + r);
        }
        let mut col_ptr = Vec::with_capacity(dim + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for col in cols.iter_mut() {
            col.sort_unstable();
            col.dedup();
            row_idx.extend_from_slice(col);
            col_ptr.push(row_idx.len());
        }
        let find = |r: usize, c: usize| -> usize {
            let s = &row_idx[col_ptr[c]..col_ptr[c + 1]];
            col_ptr[c] + s.binary_search(&r).unwrap_or(0)
        };
        let hess_pos = hess
            .iter()
            .map(|&(r, c)| if r >= c { find(r, c) } else { find(c, r) })
            .collect();
        let jac_pos = jac.iter().map(|&(r, c)| find(n + r, c)).collect();
        let jac_row = jac.iter().map(|&(r, _)| r).collect();
        let diag_pos = (0..dim).map(|j| col_ptr[j]).collect();
        let nnz = row_idx.len();
        let condensed = if backend == KktBackend::Condensed {
            Condensed::new(n, m, hess, jac, &find)?
        } else {
            None
        };
        let backend = match backend {
            KktBackend::Condensed if condensed.is_some() => {
                Backend::Condensed(Box::new(condensed.expect("checked")))
            }
            KktBackend::Dense => Backend::Dense(DenseLdlt::new(dim)),
            KktBackend::Sparse | KktBackend::SparseSupernodal | KktBackend::Condensed => {
                // (A condensed backend without any eliminable row is the sparse one.)
                let threshold = if backend == KktBackend::SparseSupernodal {
                    SupernodalThreshold::FORCE_SUPERNODAL
                } else {
                    SupernodalThreshold::AUTO
                };
                let fast = SparseLdlt::new(n, m, &col_ptr, &row_idx, true, threshold)?;
                let has_fallback =
                    kkt_ordering(n, m, &col_ptr, &row_idx, false)?.forward != fast.order;
                Backend::Sparse(Box::new(SparseBackend {
                    fast,
                    has_fallback,
                    threshold,
                    conservative: None,
                    use_conservative: false,
                    last_conservative: false,
                }))
            }
        };
        let mut row_ptr = vec![0usize; dim + 1];
        for &i in &row_idx {
            row_ptr[i + 1] += 1;
        }
        for i in 0..dim {
            row_ptr[i + 1] += row_ptr[i];
        }
        let mut fill = row_ptr.clone();
        let mut row_pos = vec![0usize; row_idx.len()];
        let mut row_col = vec![0usize; row_idx.len()];
        for j in 0..dim {
            for k in col_ptr[j]..col_ptr[j + 1] {
                let i = row_idx[k];
                row_pos[fill[i]] = k;
                row_col[fill[i]] = j;
                fill[i] += 1;
            }
        }
        Ok(KktSystem {
            n,
            m,
            col_ptr,
            row_idx,
            values: vec![0.0; nnz],
            hess_pos,
            jac_pos,
            jac_row,
            diag_pos,
            base_diag: vec![0.0; dim],
            active: vec![true; m],
            d: vec![0.0; dim],
            row_ptr,
            row_pos,
            row_col,
            cancellation_test: false,
            backend,
            inertia: Inertia::default(),
            factored_ok: false,
            rhs0: vec![0.0; dim],
            resid: vec![0.0; dim],
            corr: vec![0.0; dim],
            prev: vec![0.0; dim],
        })
    }

    /// Also counts a constraint row's pivot as zero when it is below 1e-13 of the terms
    /// its elimination subtracts (`Σ_j K_ij²/|K_jj|`), not only of the row's entries: a
    /// stricter rank test for badly scaled rows, used by the sensitivity module's nominal
    /// factorization (whose sensitivities rest on LICQ; its zero pivots are then judged
    /// by Gram–Schmidt); the interior-point solver and the working matrices of the
    /// iterative schemes keep the test against the entries.
    pub(crate) fn set_cancellation_test(&mut self, on: bool) {
        self.cancellation_test = on;
    }

    /// Total dimension `n + m`.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let k = KktSystem::new(3, 2, &[], &[], KktBackend::Dense).unwrap();
    /// assert_eq!(k.dim(), 5);
    /// ```
    pub fn dim(&self) -> usize {
        self.n + self.m
    }

    /// Number of stored lower-triangle entries.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let k = KktSystem::new(2, 1, &[(1, 0)], &[(0, 1)], KktBackend::Dense).unwrap();
    /// assert_eq!(k.nnz(), 5); // 3 diagonal + H10 + A01
    /// ```
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// `true` for the dense backend.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// assert!(KktSystem::new(1, 0, &[], &[], KktBackend::Dense).unwrap().is_dense());
    /// ```
    pub fn is_dense(&self) -> bool {
        matches!(self.backend, Backend::Dense(_))
    }

    /// Selects the active constraint rows (`active.len() == m`); inactive rows are
    /// decoupled (see the [module documentation](self)). Takes effect at the next
    /// [`KktSystem::assemble`].
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let mut k = KktSystem::new(1, 2, &[(0, 0)], &[(0, 0), (1, 0)], KktBackend::Sparse).unwrap();
    /// k.set_active_rows(&[true, false]).unwrap();
    /// k.assemble(&[1.0], &[1.0, 1.0], &[0.0]);
    /// let i = k.factor(0.0, 0.0);
    /// assert!(i.is_correct(1, 2));
    /// let mut rhs = [1.0, 2.0, 3.0];
    /// k.solve(&mut rhs, 3);
    /// assert!((rhs[2] + 3.0).abs() < 1e-12); // inactive row: Δλ = −rhs
    /// ```
    pub fn set_active_rows(&mut self, active: &[bool]) -> Result<(), NlpError> {
        if active.len() != self.m {
            return Err(NlpError::DimensionMismatch {
                what: "active rows",
                expected: self.m,
                got: active.len(),
            });
        }
        self.active.copy_from_slice(active);
        Ok(())
    }

    /// Writes the matrix values: Hessian values (order of the Hessian structure),
    /// Jacobian values (order of the Jacobian structure) and an extra primal
    /// diagonal `D_p` (length n, e.g. the barrier term Σ). The regularization is added
    /// in [`KktSystem::factor`]. Extra slice entries are ignored; missing ones are
    /// treated as zero.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let mut k = KktSystem::new(1, 0, &[(0, 0)], &[], KktBackend::Dense).unwrap();
    /// k.assemble(&[-1.0], &[], &[0.5]);
    /// assert_eq!(k.factor(0.0, 0.0).negative, 1);
    /// ```
    pub fn assemble(&mut self, hess: &[f64], jac: &[f64], primal_diag: &[f64]) {
        self.values.fill(0.0);
        for (&p, &v) in self.hess_pos.iter().zip(hess) {
            self.values[p] += v;
        }
        for ((&p, &r), &v) in self.jac_pos.iter().zip(&self.jac_row).zip(jac) {
            if self.active[r] {
                self.values[p] += v;
            }
        }
        for (&p, &v) in self.diag_pos.iter().zip(primal_diag) {
            self.values[p] += v;
        }
        for j in 0..self.dim() {
            self.base_diag[j] = self.values[self.diag_pos[j]];
        }
        for i in 0..self.m {
            if !self.active[i] {
                self.base_diag[self.n + i] = -1.0;
            }
        }
        self.factored_ok = false;
    }

    /// Sets the diagonal of the assembled matrix to `base + δ_w` (primal) and
    /// `base − δ_c` (active dual rows), factorizes, and returns the inertia. A
    /// failed factorization (zero pivot) is reported with `zero > 0`.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let mut k = KktSystem::new(2, 1, &[], &[(0, 0), (0, 1)], KktBackend::Sparse).unwrap();
    /// k.assemble(&[], &[1.0, 1.0], &[0.0, 0.0]);
    /// assert!(!k.factor(0.0, 0.0).is_correct(2, 1)); // H = 0: singular
    /// assert!(k.factor(1e-4, 0.0).is_correct(2, 1));
    /// ```
    pub fn factor(&mut self, delta_w: f64, delta_c: f64) -> Inertia {
        let n = self.n;
        for j in 0..self.dim() {
            let v = if j < n {
                self.base_diag[j] + delta_w
            } else if self.active[j - n] {
                self.base_diag[j] - delta_c
            } else {
                -1.0
            };
            self.values[self.diag_pos[j]] = v;
        }
        let dim = self.dim();
        // A pivot is numerically zero when it is tiny relative to the largest entry
        // of its row of K (cancellation, e.g. dependent constraints); see `RowScale`.
        let mut max_abs = 0.0_f64;
        for v in &self.values {
            let a = v.abs();
            if a > max_abs {
                max_abs = a;
            }
        }
        // (moved out for the factorization's borrow of the backend, put back below)
        let private = match &mut self.backend {
            Backend::Sparse(sp) => core::mem::take(&mut sp.fast.private),
            _ => Vec::new(),
        };
        let scale = RowScale {
            values: &self.values,
            col_ptr: &self.col_ptr,
            row_ptr: &self.row_ptr,
            row_pos: &self.row_pos,
            row_col: &self.row_col,
            cancellation_test: self.cancellation_test,
            max_abs,
            n,
            diag_pos: &self.diag_pos,
            private: &private,
        };
        let inertia = match &mut self.backend {
            Backend::Condensed(cd) => cd.factor(n, &self.values, &self.diag_pos, delta_c),
            Backend::Dense(dn) => {
                let a = &mut dn.a;
                a.fill(0.0);
                for j in 0..dim {
                    for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                        a[self.row_idx[k] + j * dim] = self.values[k];
                    }
                }
                // faer's blocked LDLᵀ without pivoting (the same elimination as the sparse
                // path, so the same inertia semantics); L below the diagonal, D on it.
                let stack = MemStack::new(&mut dn.mem);
                let ok = faer::linalg::cholesky::ldlt::factor::cholesky_in_place(
                    MatMut::from_column_major_slice_mut(a, dim, dim),
                    LdltRegularization::default(),
                    Par::Seq,
                    stack,
                    Default::default(),
                )
                .is_ok();
                for j in 0..dim {
                    self.d[j] = a[j + j * dim];
                }
                count_inertia(ok, &self.d, None, &scale)
            }
            Backend::Sparse(sp) => {
                let mut inertia = Inertia {
                    zero: 1,
                    ..Default::default()
                };
                if !sp.use_conservative {
                    let ok = sp.fast.factor(&self.values, &mut self.d);
                    inertia = count_inertia(ok, &self.d, Some(&sp.fast.order), &scale);
                    sp.last_conservative = false;
                }
                if inertia.zero > 0 && sp.has_fallback {
                    // A zero pivot of the fast ordering may be an artefact of leaving
                    // the dense columns out of the row placement: decide with the
                    // conservative ordering (the result of the reference method).
                    if sp.conservative.is_none() {
                        sp.conservative = SparseLdlt::new(
                            self.n,
                            self.m,
                            &self.col_ptr,
                            &self.row_idx,
                            false,
                            sp.threshold,
                        )
                        .ok();
                    }
                    if let Some(c) = &mut sp.conservative {
                        let ok = c.factor(&self.values, &mut self.d);
                        let ic =
                            count_inertia(ok, &self.d, Some(&c.order), &scale.without_private());
                        sp.last_conservative = true;
                        if ic.zero == 0 {
                            sp.use_conservative = true;
                        }
                        inertia = ic;
                    }
                }
                inertia
            }
        };
        if let Backend::Sparse(sp) = &mut self.backend {
            sp.fast.private = private;
        }
        self.factored_ok = inertia.zero == 0;
        self.inertia = inertia;
        inertia
    }

    /// Inertia of the last factorization.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let mut k = KktSystem::new(1, 0, &[], &[], KktBackend::Dense).unwrap();
    /// k.assemble(&[], &[], &[1.0]);
    /// k.factor(0.0, 0.0);
    /// assert_eq!(k.inertia().positive, 1);
    /// ```
    pub fn inertia(&self) -> Inertia {
        self.inertia
    }

    fn solve_raw(&mut self, x: &mut [f64]) {
        let dim = self.n + self.m;
        self.solve_raw_columns(x, dim, 1);
    }

    /// x ← K⁻¹ x for `ncols ≤ SOLVE_BLOCK` columns of length `dim` (column-major).
    fn solve_raw_columns(&mut self, x: &mut [f64], dim: usize, ncols: usize) {
        match &mut self.backend {
            Backend::Condensed(cd) => {
                for c in 0..ncols {
                    cd.solve(self.n, &self.values, &mut x[c * dim..(c + 1) * dim]);
                }
            }
            Backend::Dense(dn) => {
                for c in 0..ncols {
                    dense_solve(&dn.a, &self.d, &mut x[c * dim..(c + 1) * dim]);
                }
            }
            Backend::Sparse(sp) => {
                sp.active().solve_columns(x, dim, ncols);
            }
        }
    }

    /// `y = K x` with the current values (including the regularization of the last
    /// [`KktSystem::factor`]); `false` (and `y` unchanged) when `x` or `y` does not
    /// have the length [`KktSystem::dim`].
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let mut k = KktSystem::new(1, 1, &[(0, 0)], &[(0, 0)], KktBackend::Dense).unwrap();
    /// k.assemble(&[2.0], &[3.0], &[0.0]);
    /// k.factor(0.0, 0.0);
    /// let mut y = [0.0; 2];
    /// assert!(k.multiply(&[1.0, 1.0], &mut y));
    /// assert_eq!(y, [5.0, 3.0]);
    /// assert!(!k.multiply(&[1.0], &mut y)); // wrong length
    /// ```
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) -> bool {
        if x.len() != self.dim() || y.len() != self.dim() {
            return false;
        }
        y.fill(0.0);
        for j in 0..self.dim() {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                let i = self.row_idx[k];
                let v = self.values[k];
                y[i] += v * x[j];
                if i != j {
                    y[j] += v * x[i];
                }
            }
        }
        true
    }

    /// Solves `K x = rhs` in place with the factorization only: no iterative
    /// refinement and no residual (the cheapest solve, for Newton-type steps whose
    /// convergence is checked elsewhere). `false` (and `rhs` unchanged) if the last
    /// factorization failed or the length is wrong.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let mut k = KktSystem::new(1, 0, &[(0, 0)], &[], KktBackend::Dense).unwrap();
    /// k.assemble(&[4.0], &[], &[0.0]);
    /// k.factor(0.0, 0.0);
    /// let mut x = [2.0];
    /// assert!(k.solve_unrefined(&mut x));
    /// assert_eq!(x[0], 0.5);
    /// ```
    pub fn solve_unrefined(&mut self, rhs: &mut [f64]) -> bool {
        if !self.factored_ok || rhs.len() != self.dim() {
            return false;
        }
        self.solve_raw(rhs);
        true
    }

    /// [`KktSystem::solve_unrefined`] for `ncols` right-hand sides at once,
    /// stored column after column in `rhs` (`rhs.len() == ncols · dim`); the
    /// sparse factor is traversed once per four columns, which is cheaper than
    /// `ncols` single solves. `false` (and `rhs` unchanged) if the last
    /// factorization failed or the length is wrong.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let mut k = KktSystem::new(2, 0, &[(0, 0), (1, 1)], &[], KktBackend::Sparse).unwrap();
    /// k.assemble(&[2.0, 4.0], &[], &[0.0, 0.0]);
    /// k.factor(0.0, 0.0);
    /// let mut x = [2.0, 4.0, 1.0, 1.0]; // two columns
    /// assert!(k.solve_unrefined_columns(&mut x, 2));
    /// assert_eq!(x, [1.0, 1.0, 0.5, 0.25]);
    /// ```
    pub fn solve_unrefined_columns(&mut self, rhs: &mut [f64], ncols: usize) -> bool {
        let dim = self.dim();
        if !self.factored_ok || rhs.len() != ncols * dim {
            return false;
        }
        for chunk in rhs.chunks_mut(SOLVE_BLOCK * dim.max(1)) {
            let k = chunk.len().checked_div(dim).unwrap_or(0);
            self.solve_raw_columns(chunk, dim, k);
        }
        true
    }

    /// Solves `K x = rhs` in place with up to `max_refinement` steps of iterative
    /// refinement; returns the final residual ∞-norm (∞ if the last factorization
    /// failed or `rhs` has the wrong length, in which case `rhs` is left unchanged; NaN
    /// when the solution has a NaN entry, e.g. from a NaN right-hand side). A correction that increases the
    /// residual is taken back, so the result is never worse than the unrefined solve.
    ///
    /// ```
    /// # use bahn_nlp::kkt::{KktSystem, KktBackend};
    /// let mut k = KktSystem::new(1, 0, &[(0, 0)], &[], KktBackend::Sparse).unwrap();
    /// k.assemble(&[4.0], &[], &[0.0]);
    /// k.factor(0.0, 0.0);
    /// let mut x = [2.0];
    /// assert!(k.solve(&mut x, 2) < 1e-14);
    /// assert_eq!(x[0], 0.5);
    /// ```
    pub fn solve(&mut self, rhs: &mut [f64], max_refinement: usize) -> f64 {
        if !self.factored_ok || rhs.len() != self.dim() {
            return f64::INFINITY;
        }
        self.rhs0.copy_from_slice(rhs);
        self.solve_raw(rhs);
        let bnorm = self.rhs0.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let mut last = f64::INFINITY;
        let mut resid = core::mem::take(&mut self.resid);
        let mut corr = core::mem::take(&mut self.corr);
        let mut rnorm = f64::INFINITY;
        for step in 0..=max_refinement {
            self.multiply(rhs, &mut resid);
            rnorm = 0.0;
            let mut nan = false;
            for i in 0..resid.len() {
                resid[i] = self.rhs0[i] - resid[i];
                rnorm = rnorm.max(resid[i].abs());
                nan |= resid[i].is_nan();
            }
            if nan {
                // `f64::max` skips NaN: a NaN entry of the solution is no small residual
                rnorm = f64::NAN;
            }
            if step > 0 && !(rnorm <= last) {
                // the correction made it worse (or not finite): take it back
                rhs.copy_from_slice(&self.prev);
                rnorm = last;
                break;
            }
            if step == max_refinement
                || rnorm <= 1e-15 * (1.0 + bnorm)
                || rnorm >= 0.9 * last
                || !rnorm.is_finite()
            {
                break;
            }
            last = rnorm;
            corr.copy_from_slice(&resid);
            self.solve_raw(&mut corr);
            self.prev.copy_from_slice(rhs);
            for i in 0..corr.len() {
                rhs[i] += corr[i];
            }
        }
        self.resid = resid;
        self.corr = corr;
        rnorm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    /// Iterative refinement never returns a solution worse than the one it started from,
    /// and the residual it reports is the residual of what it returns: on badly scaled,
    /// nearly singular systems (entries over 16 orders of magnitude, near-dependent
    /// constraint rows), where a correction can make the residual grow.
    #[test]
    fn refinement_never_returns_a_worse_solution() {
        let mut seed = 11_u64;
        let (n, m) = (6, 3);
        let mut hess = vec![];
        for i in 0..n {
            for j in 0..=i {
                hess.push((i, j));
            }
        }
        let jac: Vec<(usize, usize)> = (0..m).flat_map(|r| (0..n).map(move |c| (r, c))).collect();
        let mut checked = 0;
        for trial in 0..400 {
            let scale = |seed: &mut u64| 10f64.powf(8.0 * lcg(seed) * 2.0);
            let hv: Vec<f64> = hess
                .iter()
                .map(|&(i, j)| {
                    let v = lcg(&mut seed) * scale(&mut seed);
                    if i == j { v.abs() + 1e-12 } else { v }
                })
                .collect();
            let base: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
            let jv: Vec<f64> = jac
                .iter()
                .map(|&(r, c)| base[c] * (1.0 + 1e-9 * r as f64) + 1e-12 * lcg(&mut seed))
                .collect();
            let rhs: Vec<f64> = (0..n + m)
                .map(|_| lcg(&mut seed) * scale(&mut seed))
                .collect();
            for be in [KktBackend::Dense, KktBackend::Sparse] {
                let mut k = KktSystem::new(n, m, &hess, &jac, be).unwrap();
                k.assemble(&hv, &jv, &vec![0.0; n]);
                let inertia = k.factor(1e-10, 1e-10 * (trial % 2) as f64);
                if inertia.zero > 0 {
                    continue;
                }
                let residual = |k: &KktSystem, x: &[f64]| {
                    let mut y = vec![0.0; n + m];
                    k.multiply(x, &mut y);
                    y.iter()
                        .zip(&rhs)
                        .fold(0.0_f64, |a, (y, b)| a.max((b - y).abs()))
                };
                let mut x0 = rhs.clone();
                k.solve(&mut x0, 0);
                let r0 = residual(&k, &x0);
                let mut x = rhs.clone();
                let reported = k.solve(&mut x, 10);
                let actual = residual(&k, &x);
                if !(r0.is_finite() && actual.is_finite()) {
                    continue;
                }
                checked += 1;
                assert!(
                    actual <= r0,
                    "trial {trial} {be:?}: refined residual {actual:e} > unrefined {r0:e}"
                );
                assert_eq!(reported, actual, "trial {trial} {be:?}: reported residual");
            }
        }
        assert!(checked > 400, "only {checked} systems checked");
    }

    /// Random sparse KKT systems: dense and sparse backends agree, inertia is
    /// (n, m, 0) for a positive definite H and full-rank A, residuals are tiny.
    #[test]
    fn dense_and_sparse_agree_on_random_systems() {
        let mut seed = 7_u64;
        for &(n, m) in &[(3, 1), (10, 4), (40, 15), (120, 50)] {
            let mut hess = vec![];
            let mut hv = vec![];
            for i in 0..n {
                hess.push((i, i));
                hv.push(4.0 + lcg(&mut seed));
                if i + 1 < n {
                    hess.push((i + 1, i));
                    hv.push(lcg(&mut seed));
                }
            }
            let mut jac = vec![];
            let mut jv = vec![];
            for r in 0..m {
                jac.push((r, r));
                jv.push(1.0 + lcg(&mut seed).abs());
                let c = (r * 7 + 3) % n;
                if c != r {
                    jac.push((r, c));
                    jv.push(lcg(&mut seed));
                }
            }
            let diag: Vec<f64> = (0..n).map(|_| lcg(&mut seed).abs()).collect();
            let rhs: Vec<f64> = (0..n + m).map(|_| lcg(&mut seed)).collect();
            let mut sols = vec![];
            for be in [
                KktBackend::Dense,
                KktBackend::Sparse,
                KktBackend::SparseSupernodal,
            ] {
                let mut k = KktSystem::new(n, m, &hess, &jac, be).unwrap();
                k.assemble(&hv, &jv, &diag);
                let inertia = k.factor(0.0, 0.0);
                assert!(inertia.is_correct(n, m), "{be:?} {inertia:?} n {n} m {m}");
                let mut x = rhs.clone();
                let r = k.solve(&mut x, 5);
                assert!(r < 1e-12, "{be:?} residual {r}");
                sols.push(x);
            }
            for s in &sols[1..] {
                for i in 0..n + m {
                    assert!((sols[0][i] - s[i]).abs() < 1e-9 * (1.0 + sols[0][i].abs()));
                }
            }
        }
    }

    /// Random indefinite systems: all backends report the same inertia (Sylvester).
    /// Interior-point structure (primal variables, one slack per inequality row with `−1`,
    /// equality rows without): the condensed backend has the dense one's inertia, also for
    /// indefinite Hessians, and the same solutions.
    #[test]
    fn condensed_backend_matches_dense_on_slack_systems() {
        let mut seed = 11_u64;
        for &(n0, mi, me) in &[(3, 4, 1), (8, 30, 3), (20, 120, 0), (6, 10, 4)] {
            let (n, m) = (n0 + mi, mi + me);
            let mut hess = vec![];
            for i in 0..n0 {
                for j in 0..=i {
                    hess.push((i, j));
                }
            }
            let mut jac = vec![];
            for r in 0..m {
                for c in 0..n0 {
                    if (r + 2 * c) % 3 != 0 || c == r % n0 {
                        jac.push((r, c));
                    }
                }
                if r < mi {
                    jac.push((r, n0 + r));
                }
            }
            for indefinite in [false, true] {
                let hv: Vec<f64> = hess
                    .iter()
                    .map(|&(i, j)| {
                        if i == j {
                            if indefinite && i == 0 {
                                -30.0
                            } else {
                                3.0 + lcg(&mut seed).abs()
                            }
                        } else {
                            0.3 * lcg(&mut seed)
                        }
                    })
                    .collect();
                let jv: Vec<f64> = jac
                    .iter()
                    .map(|&(_, c)| if c >= n0 { -1.0 } else { lcg(&mut seed) })
                    .collect();
                let diag: Vec<f64> = (0..n)
                    .map(|j| {
                        if j >= n0 {
                            0.1 + lcg(&mut seed).abs()
                        } else {
                            0.0
                        }
                    })
                    .collect();
                let rhs: Vec<f64> = (0..n + m).map(|_| lcg(&mut seed)).collect();
                for (dw, dc) in [(0.0, 0.0), (1e-3, 1e-8), (50.0, 0.0)] {
                    let mut out = vec![];
                    for be in [KktBackend::Dense, KktBackend::Condensed] {
                        let mut k = KktSystem::new(n, m, &hess, &jac, be).unwrap();
                        assert_eq!(
                            matches!(k.backend, Backend::Condensed(_)),
                            be == KktBackend::Condensed
                        );
                        k.assemble(&hv, &jv, &diag);
                        let inertia = k.factor(dw, dc);
                        let mut x = rhs.clone();
                        let r = k.solve(&mut x, 3);
                        out.push((inertia, x, r));
                    }
                    let (a, b) = (&out[0], &out[1]);
                    assert_eq!(
                        a.0, b.0,
                        "inertia n0 {n0} mi {mi} me {me} indefinite {indefinite} δ {dw}"
                    );
                    if a.0.zero == 0 {
                        assert!(b.2 < 1e-10, "residual {}", b.2);
                        for i in 0..n + m {
                            assert!(
                                (a.1[i] - b.1[i]).abs() < 1e-8 * (1.0 + a.1[i].abs()),
                                "entry {i}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn backends_agree_on_inertia_of_indefinite_systems() {
        let mut seed = 11_u64;
        for &(n, m) in &[(6, 2), (30, 10), (200, 80)] {
            let mut hess = vec![];
            let mut hv = vec![];
            for i in 0..n {
                hess.push((i, i));
                hv.push(2.0 * lcg(&mut seed) + 0.3);
                for d in [1, 3] {
                    if i + d < n {
                        hess.push((i + d, i));
                        hv.push(0.3 * lcg(&mut seed));
                    }
                }
            }
            let mut jac = vec![];
            let mut jv = vec![];
            for r in 0..m {
                for c in [r, (r * 5 + 1) % n, (r * 11 + 7) % n] {
                    jac.push((r, c));
                    jv.push(lcg(&mut seed) + 0.7);
                }
            }
            let diag = vec![0.0; n];
            let mut inertias = vec![];
            for be in [
                KktBackend::Dense,
                KktBackend::Sparse,
                KktBackend::SparseSupernodal,
            ] {
                let mut k = KktSystem::new(n, m, &hess, &jac, be).unwrap();
                k.assemble(&hv, &jv, &diag);
                inertias.push(k.factor(0.0, 1e-8));
            }
            assert_eq!(inertias[0], inertias[1], "n {n}");
            assert_eq!(inertias[0], inertias[2], "n {n}");
            assert_eq!(inertias[0].positive + inertias[0].negative, n + m);
        }
    }

    /// An indefinite H gives too few positive pivots; δ_w fixes it.
    #[test]
    fn wrong_inertia_detected_and_corrected() {
        for be in [
            KktBackend::Dense,
            KktBackend::Sparse,
            KktBackend::SparseSupernodal,
        ] {
            let mut k = KktSystem::new(2, 1, &[(0, 0), (1, 1)], &[(0, 0)], be).unwrap();
            k.assemble(&[1.0, -1.0], &[1.0], &[0.0, 0.0]);
            let i = k.factor(0.0, 0.0);
            assert_eq!((i.positive, i.negative, i.zero), (1, 2, 0), "{be:?}");
            assert!(k.factor(2.0, 0.0).is_correct(2, 1));
        }
    }

    /// Strongly active inequality rows (slack diagonal Σ = z/s ≈ 1e12 near a solution with
    /// a small barrier) give the relaxed ordering row pivots ≈ −1/Σ: tiny against the row's
    /// Jacobian entries, but not zero. They must not be taken for zero pivots, which would
    /// switch the factorization to the conservative ordering (a dense Schur complement
    /// behind the duration column) for the rest of the solve.
    #[test]
    fn strongly_active_inequality_rows_are_not_zero_pivots() {
        let mut seed = 5_u64;
        // 5 variables, a duration appearing in every row, 400 inequality rows with slacks
        let (n0, mi) = (6, 400);
        let (n, m) = (n0 + mi, mi);
        let hess: Vec<(usize, usize)> = (0..n0).map(|i| (i, i)).collect();
        let hv: Vec<f64> = (0..n0).map(|i| 1.0 + i as f64).collect();
        let mut jac = vec![];
        let mut jv = vec![];
        for r in 0..m {
            for c in [r % 5, (r + 2) % 5, 5] {
                jac.push((r, c));
                jv.push(50.0 * lcg(&mut seed));
            }
            jac.push((r, n0 + r));
            jv.push(-1.0);
        }
        // five strongly active rows (fewer than the variables), the others inactive
        // (Σ = z/s small)
        let diag: Vec<f64> = (0..n)
            .map(|j| match j {
                j if j < n0 => 0.0,
                j if j < n0 + 5 => 1e12,
                _ => 1e-6,
            })
            .collect();
        let rhs: Vec<f64> = (0..n + m).map(|_| lcg(&mut seed)).collect();
        // H ≻ 0 and Σ ≻ 0 with the slacks' −I: the inertia is (n, m, 0) (Sylvester).
        let mut k = KktSystem::new(n, m, &hess, &jac, KktBackend::Sparse).unwrap();
        k.assemble(&hv, &jv, &diag);
        let inertia = k.factor(0.0, 0.0);
        assert!(inertia.is_correct(n, m), "{inertia:?}");
        let Backend::Sparse(sp) = &k.backend else {
            panic!("sparse backend expected");
        };
        assert!(
            sp.has_fallback,
            "the orderings must differ for this test to mean anything"
        );
        assert!(!sp.last_conservative && !sp.use_conservative);
        let mut x = rhs.clone();
        k.solve(&mut x, 3);
        // the same solution as the conservative ordering's (rows after all their
        // primal neighbours), refined the same way
        let mut c = SparseLdlt::new(
            n,
            m,
            &k.col_ptr,
            &k.row_idx,
            false,
            SupernodalThreshold::AUTO,
        )
        .unwrap();
        let mut d = vec![0.0; n + m];
        assert!(c.factor(&k.values, &mut d));
        let mut xc = rhs.clone();
        c.solve_columns(&mut xc, n + m, 1);
        for _ in 0..3 {
            let mut kx = vec![0.0; n + m];
            k.multiply(&xc, &mut kx);
            let mut r: Vec<f64> = rhs.iter().zip(&kx).map(|(b, a)| b - a).collect();
            c.solve_columns(&mut r, n + m, 1);
            for (x, dx) in xc.iter_mut().zip(&r) {
                *x += dx;
            }
        }
        let xmax = xc.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        for i in 0..n + m {
            assert!(
                (x[i] - xc[i]).abs() <= 1e-9 * xmax,
                "entry {i}: {} vs {}",
                x[i],
                xc[i]
            );
        }
    }

    /// The cap must not hide a singular K: an indefinite H with H + Σ aaᵀ singular makes
    /// the private-slack row's pivot rounding noise (a counterexample found in review).
    #[test]
    fn zero_pivot_cap_does_not_hide_a_singular_kkt() {
        for &sigma in &[1e8, 1e10, 1e12, 1e14] {
            for &h1 in &[3.0, 0.7, 1.3, 5.0, 7.0, 11.0, 0.3] {
                let h2 = -sigma * h1 / (h1 + sigma);
                let mut k = KktSystem::new(
                    3,
                    1,
                    &[(0, 0), (1, 1)],
                    &[(0, 0), (0, 1), (0, 2)],
                    KktBackend::Sparse,
                )
                .unwrap();
                k.assemble(&[h1, h2], &[1.0, 1.0, -1.0], &[0.0, 0.0, sigma]);
                let inertia = k.factor(0.0, 0.0);
                assert!(
                    !inertia.is_correct(3, 1),
                    "Σ {sigma:e}, h1 {h1}: {inertia:?}"
                );
            }
        }
    }

    /// A duplicated constraint row makes K singular; δ_c > 0 regularizes it.
    #[test]
    fn rank_deficient_jacobian_needs_delta_c() {
        for be in [
            KktBackend::Dense,
            KktBackend::Sparse,
            KktBackend::SparseSupernodal,
        ] {
            let mut k = KktSystem::new(
                2,
                2,
                &[(0, 0), (1, 1)],
                &[(0, 0), (0, 1), (1, 0), (1, 1)],
                be,
            )
            .unwrap();
            k.assemble(&[1.0, 1.0], &[1.0, 1.0, 1.0, 1.0], &[0.0, 0.0]);
            assert!(!k.factor(0.0, 0.0).is_correct(2, 2), "{be:?}");
            assert!(k.factor(0.0, 1e-8).is_correct(2, 2), "{be:?}");
        }
    }
}
