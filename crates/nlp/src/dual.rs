//! Exact derivative blocks from dense functions written once, generically over the
//! scalar type, differentiated with num-dual; and a block-sparse [`Problem`] built
//! from many such blocks over variable index sets.
//!
//! A [`DenseBlock<N>`] maps `N` inputs (and the parameters) to `num_outputs()`
//! outputs. [`BlockDerivatives`] evaluates it in `f64`, with `N` passes of the scalar
//! `Dual64` (one Jacobian column each; see [`jacobian_by_columns`]) and with `Dual2SVec64<N>` applied to the
//! weighted sum `Σ wᵢ outᵢ` (one pass gives the Hessian of the Lagrangian block).
//! The dual numbers of fixed size `N` are `Copy` and live on the stack; the output
//! scratch is allocated once, so evaluation does not allocate.
//! [`ParametricBlock<N, NP>`] blocks take the parameters as the same scalar type and
//! are differentiated jointly over `N + NP` inputs, which gives the parametric
//! derivatives ∂f/∂p, ∂g/∂p and ∂²L/∂w∂p of a [`BlockProblem`].
//!
//! ```
//! use bahn_nlp::dual::{BlockDerivatives, DenseBlock};
//! use num_dual::DualNum;
//! struct Product;
//! impl DenseBlock<2> for Product {
//!     fn num_outputs(&self) -> usize { 1 }
//!     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], _p: &[f64], out: &mut [T]) {
//!         out[0] = x[0] * x[1] * x[1];
//!     }
//! }
//! let mut d = BlockDerivatives::<2>::new(1);
//! let mut jac = [0.0; 2];
//! let mut hess = [0.0; 3]; // packed lower: (0,0), (1,0), (1,1)
//! d.jacobian(&Product, &[3.0, 2.0], &[], &mut jac);
//! d.hessian(&Product, &[3.0, 2.0], &[], &[1.0], &mut hess);
//! assert_eq!(jac, [4.0, 12.0]);
//! assert_eq!(hess, [0.0, 4.0, 6.0]);
//! ```

use std::cell::RefCell;

/// The num-dual version the blocks are written against (re-exported so that
/// `DualNum` always matches).
pub use num_dual;

use num_dual::{Dual2SVec64, Dual64, DualNum, HyperDual64};

use crate::{NlpError, Problem};

/// A small dense function of `N` inputs, written once generically over the scalar.
///
/// ```
/// use bahn_nlp::dual::DenseBlock;
/// use num_dual::DualNum;
/// struct Circle;
/// impl DenseBlock<2> for Circle {
///     fn num_outputs(&self) -> usize { 1 }
///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], _: &[f64], out: &mut [T]) {
///         out[0] = x[0] * x[0] + x[1] * x[1];
///     }
/// }
/// let mut out = [0.0];
/// Circle.eval(&[3.0, 4.0], &[], &mut out);
/// assert_eq!(out[0], 25.0);
/// ```
pub trait DenseBlock<const N: usize> {
    /// Number of outputs.
    fn num_outputs(&self) -> usize;
    /// Evaluates the outputs into `out` (length `num_outputs()`).
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; N], p: &[f64], out: &mut [T]);
}

/// Reusable scratch for exact derivatives of one [`DenseBlock<N>`] shape.
///
/// ```
/// let d = bahn_nlp::dual::BlockDerivatives::<3>::new(2);
/// assert_eq!(d.num_outputs(), 2);
/// ```
#[derive(Debug)]
pub struct BlockDerivatives<const N: usize> {
    m: usize,
    d1: Vec<Dual64>,
    d2: Vec<Dual2SVec64<N>>,
}

impl<const N: usize> BlockDerivatives<N> {
    /// Scratch for a block with `m` outputs.
    ///
    /// ```
    /// let d = bahn_nlp::dual::BlockDerivatives::<1>::new(1);
    /// assert_eq!(d.num_outputs(), 1);
    /// ```
    pub fn new(m: usize) -> Self {
        BlockDerivatives {
            m,
            d1: vec![Dual64::from_re(0.0); m],
            d2: vec![Dual2SVec64::from_re(0.0); m],
        }
    }

    /// Number of outputs this scratch was built for.
    ///
    /// ```
    /// assert_eq!(bahn_nlp::dual::BlockDerivatives::<2>::new(4).num_outputs(), 4);
    /// ```
    pub fn num_outputs(&self) -> usize {
        self.m
    }

    /// Dense Jacobian, row-major `m × N`, into `jac`.
    ///
    /// ```
    /// use bahn_nlp::dual::{BlockDerivatives, DenseBlock};
    /// use num_dual::DualNum;
    /// struct F;
    /// impl DenseBlock<2> for F {
    ///     fn num_outputs(&self) -> usize { 2 }
    ///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], _: &[f64], o: &mut [T]) {
    ///         o[0] = x[0].sin(); o[1] = x[0] * x[1];
    ///     }
    /// }
    /// let mut j = [0.0; 4];
    /// BlockDerivatives::<2>::new(2).jacobian(&F, &[0.0, 2.0], &[], &mut j);
    /// assert_eq!(j, [1.0, 0.0, 2.0, 0.0]);
    /// ```
    pub fn jacobian<F: DenseBlock<N> + ?Sized>(
        &mut self,
        f: &F,
        x: &[f64; N],
        p: &[f64],
        jac: &mut [f64],
    ) {
        let mut xd: [Dual64; N] = core::array::from_fn(|i| Dual64::from_re(x[i]));
        jacobian_by_columns(&mut xd, &mut self.d1, jac, |x, o| f.eval(x, p, o));
    }

    /// Packed lower-triangular Hessian (row-major: `(0,0), (1,0), (1,1), (2,0), …`,
    /// `N(N+1)/2` entries) of `Σ wᵢ outᵢ`.
    ///
    /// ```
    /// use bahn_nlp::dual::{BlockDerivatives, DenseBlock};
    /// use num_dual::DualNum;
    /// struct F;
    /// impl DenseBlock<2> for F {
    ///     fn num_outputs(&self) -> usize { 2 }
    ///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], _: &[f64], o: &mut [T]) {
    ///         o[0] = x[0] * x[0]; o[1] = x[0] * x[1];
    ///     }
    /// }
    /// let mut h = [0.0; 3];
    /// BlockDerivatives::<2>::new(2).hessian(&F, &[1.0, 1.0], &[], &[2.0, 3.0], &mut h);
    /// assert_eq!(h, [4.0, 3.0, 0.0]);
    /// ```
    pub fn hessian<F: DenseBlock<N> + ?Sized>(
        &mut self,
        f: &F,
        x: &[f64; N],
        p: &[f64],
        weights: &[f64],
        hess: &mut [f64],
    ) {
        let xd: [Dual2SVec64<N>; N] =
            core::array::from_fn(|i| Dual2SVec64::from_re(x[i]).derivative(i));
        f.eval(&xd, p, &mut self.d2);
        let mut acc = Dual2SVec64::<N>::from_re(0.0);
        for (o, &w) in self.d2.iter().zip(weights) {
            if w != 0.0 {
                acc += *o * w;
            }
        }
        let mut k = 0;
        match &acc.v2.0 {
            Some(h) => {
                for r in 0..N {
                    for c in 0..=r {
                        hess[k] = h[(r, c)];
                        k += 1;
                    }
                }
            }
            None => hess[..N * (N + 1) / 2].fill(0.0),
        }
    }
}

/// The dense Jacobian (row-major `m × n`) of `eval: x ↦ out` by `n` passes of the scalar
/// dual number `Dual64`, one per input. Scalar duals are plain `Copy` pairs: through long
/// computations (integrators, rigid-body recursions) this is much cheaper than one pass of a
/// vector dual, whose derivative parts are copied with every operation. `x` holds the
/// inputs (derivative parts zero; restored on return), `eval` writes the `m = out.len()`
/// outputs.
///
/// ```
/// use bahn_nlp::dual::jacobian_by_columns;
/// use bahn_nlp::dual::num_dual::{Dual64, DualNum};
/// let mut x = [Dual64::from_re(2.0), Dual64::from_re(3.0)];
/// let mut out = [Dual64::from_re(0.0); 2];
/// let mut jac = [0.0; 4];
/// jacobian_by_columns(&mut x, &mut out, &mut jac, |x, o| {
///     o[0] = x[0] * x[1];
///     o[1] = x[0].sin();
/// });
/// assert_eq!(jac, [3.0, 2.0, 2.0_f64.cos(), 0.0]);
/// ```
pub fn jacobian_by_columns<X, E>(x: &mut X, out: &mut [Dual64], jac: &mut [f64], eval: E)
where
    X: AsMut<[Dual64]> + ?Sized,
    E: FnMut(&X, &mut [Dual64]),
{
    jacobian_by_columns_where(x, out, jac, |_| true, eval);
}

/// [`jacobian_by_columns`] for the columns `a` with `column(a)` only; the others are left
/// as they are in `jac` (the caller knows them, e.g. zero for an input the function does not
/// read). With no pass at all, `out` is not written.
///
/// ```
/// use bahn_nlp::dual::jacobian_by_columns_where;
/// use bahn_nlp::dual::num_dual::{Dual64, DualNum};
/// let mut x = [Dual64::from_re(2.0), Dual64::from_re(3.0)];
/// let mut out = [Dual64::from_re(0.0)];
/// let mut jac = [7.0, 0.0];
/// jacobian_by_columns_where(&mut x, &mut out, &mut jac, |a| a == 1, |x, o| o[0] = x[1] * x[1]);
/// assert_eq!(jac, [7.0, 6.0]);
/// ```
pub fn jacobian_by_columns_where<X, C, E>(
    x: &mut X,
    out: &mut [Dual64],
    jac: &mut [f64],
    column: C,
    mut eval: E,
) where
    X: AsMut<[Dual64]> + ?Sized,
    C: Fn(usize) -> bool,
    E: FnMut(&X, &mut [Dual64]),
{
    let (n, m) = (x.as_mut().len(), out.len());
    for a in (0..n).filter(|&a| column(a)) {
        x.as_mut()[a].eps = 1.0;
        eval(x, out);
        for r in 0..m {
            jac[r * n + a] = out[r].eps;
        }
        x.as_mut()[a].eps = 0.0;
    }
}

/// The dense Hessian (row-major `n × n`) of `Σ weights_o out_o` by `n (n + 1) / 2` passes of
/// the scalar hyper-dual number (`∂²/∂x_a∂x_b` from the seeds `ε₁ = e_a`, `ε₂ = e_b`). `x`
/// holds the inputs (derivative parts zero; restored on return), `eval` writes as many
/// outputs as there are `weights`.
///
/// ```
/// use bahn_nlp::dual::hessian_by_pairs;
/// use bahn_nlp::dual::num_dual::{DualNum, HyperDual64};
/// let mut x = [HyperDual64::from_re(2.0), HyperDual64::from_re(3.0)];
/// let mut out = [HyperDual64::from_re(0.0)];
/// let mut hess = [0.0; 4];
/// hessian_by_pairs(&mut x, &mut out, &[2.0], &mut hess, |x, o| o[0] = x[0] * x[0] * x[1]);
/// assert_eq!(hess, [12.0, 8.0, 8.0, 0.0]); // 2 · [2x₁, 2x₀; 2x₀, 0]
/// ```
pub fn hessian_by_pairs<X, E>(
    x: &mut X,
    out: &mut [HyperDual64],
    weights: &[f64],
    hess: &mut [f64],
    eval: E,
) where
    X: AsMut<[HyperDual64]> + ?Sized,
    E: FnMut(&X, &mut [HyperDual64]),
{
    hessian_by_pairs_where(x, out, weights, hess, |_, _| true, eval);
}

/// [`hessian_by_pairs`] for the pairs `a ≤ b` with `pair(a, b)` only; the other entries are
/// set to 0 (second derivatives known to vanish, e.g. of an input the function does not
/// read, or of one it is affine in).
///
/// ```
/// use bahn_nlp::dual::hessian_by_pairs_where;
/// use bahn_nlp::dual::num_dual::{DualNum, HyperDual64};
/// let mut x = [HyperDual64::from_re(2.0), HyperDual64::from_re(3.0)];
/// let mut out = [HyperDual64::from_re(0.0)];
/// let mut hess = [9.0; 4];
/// // x₀² x₁ is affine in x₁: the pair (1, 1) is skipped
/// hessian_by_pairs_where(&mut x, &mut out, &[1.0], &mut hess, |a, b| !(a == 1 && b == 1),
///     |x, o| o[0] = x[0] * x[0] * x[1]);
/// assert_eq!(hess, [6.0, 4.0, 4.0, 0.0]);
/// ```
pub fn hessian_by_pairs_where<X, P, E>(
    x: &mut X,
    out: &mut [HyperDual64],
    weights: &[f64],
    hess: &mut [f64],
    pair: P,
    eval: E,
) where
    X: AsMut<[HyperDual64]> + ?Sized,
    P: Fn(usize, usize) -> bool,
    E: FnMut(&X, &mut [HyperDual64]),
{
    let n = x.as_mut().len();
    pair_passes(x, out, pair, eval, |a, b, o| {
        let h: f64 = o.map_or(0.0, |o| {
            o.iter()
                .zip(weights)
                .filter(|(_, w)| **w != 0.0)
                .map(|(o, w)| o.eps1eps2 * w)
                .sum()
        });
        hess[a * n + b] = h;
        hess[b * n + a] = h;
    });
}

/// The hyper-dual passes of the pairs `a ≤ b` of `x`'s inputs with `pair(a, b)` (seeds
/// `ε₁ = e_a`, `ε₂ = e_b`), handing each pass's outputs to `store(a, b, Some(out))`, and
/// `store(a, b, None)` for the skipped pairs; `x`'s derivative parts are restored.
fn pair_passes<X, P, E, S>(x: &mut X, out: &mut [HyperDual64], pair: P, mut eval: E, mut store: S)
where
    X: AsMut<[HyperDual64]> + ?Sized,
    P: Fn(usize, usize) -> bool,
    E: FnMut(&X, &mut [HyperDual64]),
    S: FnMut(usize, usize, Option<&[HyperDual64]>),
{
    let n = x.as_mut().len();
    for a in 0..n {
        for b in a..n {
            if !pair(a, b) {
                store(a, b, None);
                continue;
            }
            x.as_mut()[a].eps1 = 1.0;
            x.as_mut()[b].eps2 = 1.0;
            eval(x, out);
            store(a, b, Some(out));
            x.as_mut()[a].eps1 = 0.0;
            x.as_mut()[b].eps2 = 0.0;
        }
    }
}

/// The dense Hessian of every output (`out.len()` row-major `n × n` blocks, output after
/// output, into `hess`) by the `n (n + 1) / 2` passes of [`hessian_by_pairs`]; any weighted
/// sum of them is then a sum of blocks, without further passes.
///
/// ```
/// use bahn_nlp::dual::output_hessians_by_pairs;
/// use bahn_nlp::dual::num_dual::{DualNum, HyperDual64};
/// let mut x = [HyperDual64::from_re(2.0), HyperDual64::from_re(3.0)];
/// let mut out = [HyperDual64::from_re(0.0); 2];
/// let mut hess = [0.0; 8];
/// output_hessians_by_pairs(&mut x, &mut out, &mut hess, |x, o| {
///     o[0] = x[0] * x[0] * x[1];
///     o[1] = x[1] * x[1];
/// });
/// assert_eq!(hess, [6.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
/// ```
pub fn output_hessians_by_pairs<X, E>(x: &mut X, out: &mut [HyperDual64], hess: &mut [f64], eval: E)
where
    X: AsMut<[HyperDual64]> + ?Sized,
    E: FnMut(&X, &mut [HyperDual64]),
{
    output_hessians_by_pairs_where(x, out, hess, |_, _| true, eval);
}

/// [`output_hessians_by_pairs`] for the pairs `a ≤ b` with `pair(a, b)` only; the other
/// entries of every block are set to 0.
///
/// ```
/// use bahn_nlp::dual::output_hessians_by_pairs_where;
/// use bahn_nlp::dual::num_dual::{DualNum, HyperDual64};
/// let mut x = [HyperDual64::from_re(2.0), HyperDual64::from_re(3.0)];
/// let mut out = [HyperDual64::from_re(0.0)];
/// let mut hess = [9.0; 4];
/// output_hessians_by_pairs_where(&mut x, &mut out, &mut hess, |a, _| a == 0, |x, o| o[0] = x[0] * x[1]);
/// assert_eq!(hess, [0.0, 1.0, 1.0, 0.0]);
/// ```
pub fn output_hessians_by_pairs_where<X, P, E>(
    x: &mut X,
    out: &mut [HyperDual64],
    hess: &mut [f64],
    pair: P,
    eval: E,
) where
    X: AsMut<[HyperDual64]> + ?Sized,
    P: Fn(usize, usize) -> bool,
    E: FnMut(&X, &mut [HyperDual64]),
{
    let (n, m) = (x.as_mut().len(), out.len());
    let nn = n * n;
    pair_passes(x, out, pair, eval, |a, b, o| {
        for k in 0..m {
            let v = o.map_or(0.0, |o| o[k].eps1eps2);
            hess[k * nn + a * n + b] = v;
            hess[k * nn + b * n + a] = v;
        }
    });
}

/// Object-safe view of a block placed in a [`BlockProblem`].
trait PlacedBlock {
    fn n_in(&self) -> usize;
    fn n_out(&self) -> usize;
    fn vars(&self) -> &[usize];
    fn value(&self, w: &[f64], p: &[f64], out: &mut [f64]);
    fn jacobian(&self, w: &[f64], p: &[f64], out: &mut [f64]);
    fn hessian(&self, w: &[f64], p: &[f64], weights: &[f64], out: &mut [f64]);
    /// Global parameter indices the block reads (empty: no parameter dependence).
    fn params(&self) -> &[usize] {
        &[]
    }
    /// ∂out/∂p, row-major `n_out × params().len()`.
    fn param_jacobian(&self, _w: &[f64], _p: &[f64], _out: &mut [f64]) {}
    /// ∂²(Σ wᵢ outᵢ)/∂x∂p, row-major `n_in × params().len()`.
    fn mixed_hessian(&self, _w: &[f64], _p: &[f64], _weights: &[f64], _out: &mut [f64]) {}
    /// Packed lower-triangle positions `(r, c)`, `r > c`, of inputs that are the same
    /// variable (see [`doubled_pairs`]).
    fn doubled(&self) -> &[usize];
}

/// The packed lower-triangle positions (`(0,0), (1,0), (1,1), …`) of the block input
/// pairs `r > c` with `vars[r] == vars[c]`. Such a pair lands on the diagonal entry of its
/// variable, which holds `h_rc + h_cr = 2 h_rc` of the full symmetric block Hessian; the
/// packed triangle has `h_rc` once, so its value is doubled there.
fn doubled_pairs(vars: &[usize]) -> Vec<usize> {
    let mut out = vec![];
    let mut k = 0;
    for r in 0..vars.len() {
        for c in 0..=r {
            if c < r && vars[r] == vars[c] {
                out.push(k);
            }
            k += 1;
        }
    }
    out
}

/// A dense block that also depends on parameters `p` (given as the same scalar
/// type, so num-dual differentiates with respect to them too). Placed with
/// [`BlockProblem::add_parametric_objective`] /
/// [`BlockProblem::add_parametric_constraint`], it supplies the parametric
/// derivatives ∂f/∂p, ∂g/∂p and ∂²L/∂w∂p for the sensitivity layer.
///
/// ```
/// use bahn_nlp::dual::ParametricBlock;
/// use bahn_nlp::dual::num_dual::DualNum;
/// struct Shift;
/// impl ParametricBlock<1, 1> for Shift {
///     fn num_outputs(&self) -> usize { 1 }
///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 1], p: &[T; 1], o: &mut [T]) {
///         o[0] = p[0] - x[0];
///     }
/// }
/// let mut o = [0.0];
/// Shift.eval(&[1.0], &[3.0], &mut o);
/// assert_eq!(o[0], 2.0);
/// ```
pub trait ParametricBlock<const N: usize, const NP: usize> {
    /// Number of outputs.
    fn num_outputs(&self) -> usize;
    /// Evaluates the outputs into `out`.
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; N], p: &[T; NP], out: &mut [T]);
}

/// A parametric block with joint derivatives over `NT = N + NP` inputs.
struct PlacedParam<F, const N: usize, const NP: usize, const NT: usize> {
    f: F,
    vars: [usize; N],
    params: [usize; NP],
    m: usize,
    d1: RefCell<Vec<Dual64>>,
    d2: RefCell<Vec<Dual2SVec64<NT>>>,
    doubled: Vec<usize>,
}

impl<F: ParametricBlock<N, NP>, const N: usize, const NP: usize, const NT: usize>
    PlacedParam<F, N, NP, NT>
{
    /// ∂out/∂w (`wrt_params` false, row-major `m × N`) or ∂out/∂p (row-major `m × NP`)
    /// by scalar dual passes, one per input.
    fn jacobian_d1(&self, w: &[f64], p: &[f64], wrt_params: bool, out: &mut [f64]) {
        let mut x: [Dual64; N] = core::array::from_fn(|i| Dual64::from_re(w[self.vars[i]]));
        let mut q: [Dual64; NP] = core::array::from_fn(|i| Dual64::from_re(p[self.params[i]]));
        let mut d1 = self.d1.borrow_mut();
        if wrt_params {
            jacobian_by_columns(&mut q, &mut d1, out, |q, o| self.f.eval(&x, q, o));
        } else {
            jacobian_by_columns(&mut x, &mut d1, out, |x, o| self.f.eval(x, &q, o));
        }
    }
    fn eval_d2(&self, w: &[f64], p: &[f64], weights: &[f64]) -> Dual2SVec64<NT> {
        let z: [Dual2SVec64<NT>; NT] = core::array::from_fn(|i| {
            let v = if i < N {
                w[self.vars[i]]
            } else {
                p[self.params[i - N]]
            };
            Dual2SVec64::from_re(v).derivative(i)
        });
        let x: [Dual2SVec64<NT>; N] = core::array::from_fn(|i| z[i]);
        let q: [Dual2SVec64<NT>; NP] = core::array::from_fn(|i| z[N + i]);
        let mut d2 = self.d2.borrow_mut();
        self.f.eval(&x, &q, &mut d2);
        let mut acc = Dual2SVec64::<NT>::from_re(0.0);
        for (o, &wt) in d2.iter().zip(weights) {
            if wt != 0.0 {
                acc += *o * wt;
            }
        }
        acc
    }
}

impl<F: ParametricBlock<N, NP>, const N: usize, const NP: usize, const NT: usize> PlacedBlock
    for PlacedParam<F, N, NP, NT>
{
    fn n_in(&self) -> usize {
        N
    }
    fn n_out(&self) -> usize {
        self.m
    }
    fn vars(&self) -> &[usize] {
        &self.vars
    }
    fn params(&self) -> &[usize] {
        &self.params
    }
    fn doubled(&self) -> &[usize] {
        &self.doubled
    }
    fn value(&self, w: &[f64], p: &[f64], out: &mut [f64]) {
        let x: [f64; N] = core::array::from_fn(|i| w[self.vars[i]]);
        let q: [f64; NP] = core::array::from_fn(|i| p[self.params[i]]);
        self.f.eval(&x, &q, out);
    }
    fn jacobian(&self, w: &[f64], p: &[f64], out: &mut [f64]) {
        self.jacobian_d1(w, p, false, out);
    }
    fn param_jacobian(&self, w: &[f64], p: &[f64], out: &mut [f64]) {
        self.jacobian_d1(w, p, true, out);
    }
    fn hessian(&self, w: &[f64], p: &[f64], weights: &[f64], out: &mut [f64]) {
        let acc = self.eval_d2(w, p, weights);
        let mut k = 0;
        for r in 0..N {
            for c in 0..=r {
                out[k] = acc.v2.0.as_ref().map_or(0.0, |h| h[(r, c)]);
                k += 1;
            }
        }
    }
    fn mixed_hessian(&self, w: &[f64], p: &[f64], weights: &[f64], out: &mut [f64]) {
        let acc = self.eval_d2(w, p, weights);
        for r in 0..N {
            for k in 0..NP {
                out[r * NP + k] = acc.v2.0.as_ref().map_or(0.0, |h| h[(r, N + k)]);
            }
        }
    }
}

struct Placed<F, const N: usize> {
    f: F,
    vars: [usize; N],
    m: usize,
    deriv: RefCell<BlockDerivatives<N>>,
    doubled: Vec<usize>,
}

impl<F: DenseBlock<N>, const N: usize> Placed<F, N> {
    fn gather(&self, w: &[f64]) -> [f64; N] {
        core::array::from_fn(|i| w[self.vars[i]])
    }
}

impl<F: DenseBlock<N>, const N: usize> PlacedBlock for Placed<F, N> {
    fn n_in(&self) -> usize {
        N
    }
    fn n_out(&self) -> usize {
        self.m
    }
    fn vars(&self) -> &[usize] {
        &self.vars
    }
    fn value(&self, w: &[f64], p: &[f64], out: &mut [f64]) {
        let x = self.gather(w);
        self.f.eval(&x, p, out);
    }
    fn jacobian(&self, w: &[f64], p: &[f64], out: &mut [f64]) {
        let x = self.gather(w);
        self.deriv.borrow_mut().jacobian(&self.f, &x, p, out);
    }
    fn hessian(&self, w: &[f64], p: &[f64], weights: &[f64], out: &mut [f64]) {
        let x = self.gather(w);
        self.deriv
            .borrow_mut()
            .hessian(&self.f, &x, p, weights, out);
    }
    fn doubled(&self) -> &[usize] {
        &self.doubled
    }
}

/// A [`Problem`] assembled from many dense blocks over variable index sets: the
/// objective is the sum of the objective blocks' single outputs, the constraints are
/// the outputs of the constraint blocks stacked in the order they were added.
/// Jacobian and Hessian structures are the union of the dense block patterns
/// (duplicates are summed by the solver). A block may read one variable through several
/// of its inputs (`vars` with repeated indices): its derivatives are those of the
/// composed function. Evaluation writes each block's values into its slice of the value
/// array: no allocation per call (the scratch is sized when a block is added).
///
/// ```
/// use bahn_nlp::dual::{BlockProblem, DenseBlock};
/// use bahn_nlp::{Solver, Settings};
/// use num_dual::DualNum;
/// struct Sq(f64);
/// impl DenseBlock<1> for Sq {
///     fn num_outputs(&self) -> usize { 1 }
///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 1], _: &[f64], o: &mut [T]) {
///         o[0] = (x[0] - self.0) * (x[0] - self.0);
///     }
/// }
/// struct Sum;
/// impl DenseBlock<2> for Sum {
///     fn num_outputs(&self) -> usize { 1 }
///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], _: &[f64], o: &mut [T]) {
///         o[0] = x[0] + x[1];
///     }
/// }
/// let mut bp = BlockProblem::new(2, 0);
/// bp.add_objective(Sq(1.0), [0]).unwrap();
/// bp.add_objective(Sq(2.0), [1]).unwrap();
/// bp.add_constraint(Sum, [0, 1], &[1.0], &[1.0]).unwrap();
/// let r = Solver::new(&bp, Settings::default()).unwrap().solve(&bp);
/// assert!((r.w[0] - 0.0).abs() < 1e-7 && (r.w[1] - 1.0).abs() < 1e-7);
/// ```
pub struct BlockProblem {
    n: usize,
    np: usize,
    wl: Vec<f64>,
    wu: Vec<f64>,
    w0: Vec<f64>,
    gl: Vec<f64>,
    gu: Vec<f64>,
    objective: Vec<Box<dyn PlacedBlock>>,
    constraints: Vec<(usize, Box<dyn PlacedBlock>)>,
    scratch: RefCell<Vec<f64>>,
}

impl core::fmt::Debug for BlockProblem {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("BlockProblem")
            .field("n", &self.n)
            .field("m", &self.gl.len())
            .field("objective_blocks", &self.objective.len())
            .field("constraint_blocks", &self.constraints.len())
            .finish()
    }
}

impl BlockProblem {
    /// `n` free variables (bounds ±∞, start 0) and `np` parameters.
    ///
    /// ```
    /// let bp = bahn_nlp::dual::BlockProblem::new(3, 0);
    /// assert_eq!(bahn_nlp::Problem::num_variables(&bp), 3);
    /// ```
    pub fn new(n: usize, np: usize) -> Self {
        BlockProblem {
            n,
            np,
            wl: vec![f64::NEG_INFINITY; n],
            wu: vec![f64::INFINITY; n],
            w0: vec![0.0; n],
            gl: vec![],
            gu: vec![],
            objective: vec![],
            constraints: vec![],
            scratch: RefCell::new(vec![]),
        }
    }

    /// Sets the bounds of variable `i`.
    ///
    /// ```
    /// let mut bp = bahn_nlp::dual::BlockProblem::new(1, 0);
    /// assert!(bp.set_bounds(0, 0.0, 1.0).is_ok());
    /// assert!(bp.set_bounds(1, 0.0, 1.0).is_err());
    /// ```
    pub fn set_bounds(&mut self, i: usize, lower: f64, upper: f64) -> Result<(), NlpError> {
        if i >= self.n {
            return Err(NlpError::DimensionMismatch {
                what: "variable index",
                expected: self.n,
                got: i,
            });
        }
        self.wl[i] = lower;
        self.wu[i] = upper;
        Ok(())
    }

    /// Sets the start point.
    ///
    /// ```
    /// let mut bp = bahn_nlp::dual::BlockProblem::new(2, 0);
    /// assert!(bp.set_initial_point(&[1.0]).is_err());
    /// ```
    pub fn set_initial_point(&mut self, w0: &[f64]) -> Result<(), NlpError> {
        if w0.len() != self.n {
            return Err(NlpError::DimensionMismatch {
                what: "initial point",
                expected: self.n,
                got: w0.len(),
            });
        }
        self.w0.copy_from_slice(w0);
        Ok(())
    }

    fn check_vars(&self, vars: &[usize]) -> Result<(), NlpError> {
        for &v in vars {
            if v >= self.n {
                return Err(NlpError::DimensionMismatch {
                    what: "block variable index",
                    expected: self.n,
                    got: v,
                });
            }
        }
        Ok(())
    }

    /// Adds an objective block (its first output is added to f).
    ///
    /// ```
    /// # use bahn_nlp::dual::{BlockProblem, DenseBlock};
    /// # use num_dual::DualNum;
    /// # struct Sq;
    /// # impl DenseBlock<1> for Sq {
    /// #   fn num_outputs(&self) -> usize { 1 }
    /// #   fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 1], _: &[f64], o: &mut [T]) { o[0] = x[0] * x[0]; }
    /// # }
    /// let mut bp = BlockProblem::new(1, 0);
    /// assert!(bp.add_objective(Sq, [3]).is_err());
    /// ```
    pub fn add_objective<F: DenseBlock<N> + 'static, const N: usize>(
        &mut self,
        f: F,
        vars: [usize; N],
    ) -> Result<(), NlpError> {
        self.check_vars(&vars)?;
        let m = f.num_outputs();
        if m != 1 {
            return Err(NlpError::DimensionMismatch {
                what: "objective block outputs",
                expected: 1,
                got: m,
            });
        }
        self.grow_scratch(m.max(N));
        self.objective.push(Box::new(Placed {
            f,
            vars,
            m,
            deriv: RefCell::new(BlockDerivatives::new(m)),
            doubled: doubled_pairs(&vars),
        }));
        Ok(())
    }

    /// Adds a constraint block with bounds `lower ≤ out ≤ upper` (length `num_outputs()`);
    /// returns the index of its first constraint row.
    ///
    /// ```
    /// # use bahn_nlp::dual::{BlockProblem, DenseBlock};
    /// # use num_dual::DualNum;
    /// # struct Sq;
    /// # impl DenseBlock<1> for Sq {
    /// #   fn num_outputs(&self) -> usize { 1 }
    /// #   fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 1], _: &[f64], o: &mut [T]) { o[0] = x[0] * x[0]; }
    /// # }
    /// let mut bp = BlockProblem::new(1, 0);
    /// assert_eq!(bp.add_constraint(Sq, [0], &[0.0], &[1.0]).unwrap(), 0);
    /// assert_eq!(bp.add_constraint(Sq, [0], &[0.0], &[1.0]).unwrap(), 1);
    /// assert!(bp.add_constraint(Sq, [0], &[0.0, 1.0], &[1.0]).is_err());
    /// ```
    pub fn add_constraint<F: DenseBlock<N> + 'static, const N: usize>(
        &mut self,
        f: F,
        vars: [usize; N],
        lower: &[f64],
        upper: &[f64],
    ) -> Result<usize, NlpError> {
        self.check_vars(&vars)?;
        let m = f.num_outputs();
        if lower.len() != m || upper.len() != m {
            return Err(NlpError::DimensionMismatch {
                what: "constraint block bounds",
                expected: m,
                got: lower.len().max(upper.len()),
            });
        }
        let row0 = self.gl.len();
        self.gl.extend_from_slice(lower);
        self.gu.extend_from_slice(upper);
        self.grow_scratch(m);
        self.constraints.push((
            row0,
            Box::new(Placed {
                f,
                vars,
                m,
                deriv: RefCell::new(BlockDerivatives::new(m)),
                doubled: doubled_pairs(&vars),
            }),
        ));
        Ok(row0)
    }

    fn check_params<const NP: usize, const N: usize, const NT: usize>(
        &self,
        params: &[usize; NP],
    ) -> Result<(), NlpError> {
        if NT != N + NP {
            return Err(NlpError::DimensionMismatch {
                what: "parametric block NT (must be N + NP)",
                expected: N + NP,
                got: NT,
            });
        }
        for &k in params {
            if k >= self.np {
                return Err(NlpError::DimensionMismatch {
                    what: "block parameter index",
                    expected: self.np,
                    got: k,
                });
            }
        }
        Ok(())
    }

    /// Adds a parametric objective block (one output) reading variables `vars` and
    /// parameters `params`. `NT` must be `N + NP` (the joint dual size; Rust cannot
    /// compute it from the other two yet).
    ///
    /// ```
    /// use bahn_nlp::dual::{BlockProblem, ParametricBlock, num_dual::DualNum};
    /// use bahn_nlp::Problem;
    /// struct Track; // (x − p)²
    /// impl ParametricBlock<1, 1> for Track {
    ///     fn num_outputs(&self) -> usize { 1 }
    ///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 1], p: &[T; 1], o: &mut [T]) {
    ///         o[0] = (x[0] - p[0]) * (x[0] - p[0]);
    ///     }
    /// }
    /// let mut bp = BlockProblem::new(1, 1);
    /// bp.add_parametric_objective::<_, 1, 1, 2>(Track, [0], [0]).unwrap();
    /// let mut g = [0.0];
    /// bp.objective_parameter_gradient(&[3.0], &[1.0], &mut g).unwrap();
    /// assert_eq!(g[0], -4.0); // ∂/∂p (x − p)² = −2(x − p)
    /// assert!(bp.add_parametric_objective::<_, 1, 1, 3>(Track, [0], [0]).is_err());
    /// ```
    pub fn add_parametric_objective<
        F: ParametricBlock<N, NP> + 'static,
        const N: usize,
        const NP: usize,
        const NT: usize,
    >(
        &mut self,
        f: F,
        vars: [usize; N],
        params: [usize; NP],
    ) -> Result<(), NlpError> {
        self.check_vars(&vars)?;
        self.check_params::<NP, N, NT>(&params)?;
        let m = f.num_outputs();
        if m != 1 {
            return Err(NlpError::DimensionMismatch {
                what: "objective block outputs",
                expected: 1,
                got: m,
            });
        }
        self.grow_scratch(m.max(N).max(NP));
        self.objective.push(Box::new(PlacedParam::<F, N, NP, NT> {
            f,
            vars,
            params,
            m,
            d1: RefCell::new(vec![Dual64::from_re(0.0); m]),
            d2: RefCell::new(vec![Dual2SVec64::from_re(0.0); m]),
            doubled: doubled_pairs(&vars),
        }));
        Ok(())
    }

    /// Adds a parametric constraint block; returns its first constraint row.
    /// `NT` must be `N + NP`.
    ///
    /// ```
    /// use bahn_nlp::dual::{BlockProblem, ParametricBlock, num_dual::DualNum};
    /// use bahn_nlp::Problem;
    /// struct Lower; // −x + p ≤ 0
    /// impl ParametricBlock<1, 1> for Lower {
    ///     fn num_outputs(&self) -> usize { 1 }
    ///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 1], p: &[T; 1], o: &mut [T]) {
    ///         o[0] = p[0] - x[0];
    ///     }
    /// }
    /// let mut bp = BlockProblem::new(1, 1);
    /// bp.add_parametric_constraint::<_, 1, 1, 2>(Lower, [0], [0], &[f64::NEG_INFINITY], &[0.0]).unwrap();
    /// assert_eq!(bp.constraint_parameter_jacobian_structure().unwrap(), vec![(0, 0)]);
    /// let mut v = [0.0];
    /// bp.constraint_parameter_jacobian_values(&[2.0], &[1.0], &mut v).unwrap();
    /// assert_eq!(v[0], 1.0);
    /// ```
    pub fn add_parametric_constraint<
        F: ParametricBlock<N, NP> + 'static,
        const N: usize,
        const NP: usize,
        const NT: usize,
    >(
        &mut self,
        f: F,
        vars: [usize; N],
        params: [usize; NP],
        lower: &[f64],
        upper: &[f64],
    ) -> Result<usize, NlpError> {
        self.check_vars(&vars)?;
        self.check_params::<NP, N, NT>(&params)?;
        let m = f.num_outputs();
        if lower.len() != m || upper.len() != m {
            return Err(NlpError::DimensionMismatch {
                what: "constraint block bounds",
                expected: m,
                got: lower.len().max(upper.len()),
            });
        }
        let row0 = self.gl.len();
        self.gl.extend_from_slice(lower);
        self.gu.extend_from_slice(upper);
        self.grow_scratch(m);
        self.constraints.push((
            row0,
            Box::new(PlacedParam::<F, N, NP, NT> {
                f,
                vars,
                params,
                m,
                d1: RefCell::new(vec![Dual64::from_re(0.0); m]),
                d2: RefCell::new(vec![Dual2SVec64::from_re(0.0); m]),
                doubled: doubled_pairs(&vars),
            }),
        ));
        Ok(row0)
    }

    fn grow_scratch(&mut self, m: usize) {
        let mut s = self.scratch.borrow_mut();
        if s.len() < m {
            s.resize(m, 0.0);
        }
    }
}

fn packed_lower_pairs(vars: &[usize], out: &mut Vec<(usize, usize)>) {
    for r in 0..vars.len() {
        for c in 0..=r {
            let (a, b) = (vars[r], vars[c]);
            out.push(if a >= b { (a, b) } else { (b, a) });
        }
    }
}

impl Problem for BlockProblem {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        self.gl.len()
    }
    fn num_parameters(&self) -> usize {
        self.np
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.copy_from_slice(&self.wl);
        wu.copy_from_slice(&self.wu);
        gl.copy_from_slice(&self.gl);
        gu.copy_from_slice(&self.gu);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.copy_from_slice(&self.w0);
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        let mut s = self.scratch.borrow_mut();
        let mut f = 0.0;
        for b in &self.objective {
            b.value(w, p, &mut s[..1]);
            f += s[0];
        }
        f
    }
    fn gradient(&self, w: &[f64], p: &[f64], grad: &mut [f64]) {
        grad.fill(0.0);
        // sized for every block's inputs when it was added: no allocation here
        let mut s = self.scratch.borrow_mut();
        for b in &self.objective {
            let k = b.n_in();
            b.jacobian(w, p, &mut s[..k]);
            for (i, &v) in b.vars().iter().enumerate() {
                grad[v] += s[i];
            }
        }
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for (row0, b) in &self.constraints {
            b.value(w, p, &mut g[*row0..*row0 + b.n_out()]);
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = vec![];
        for (row0, b) in &self.constraints {
            for r in 0..b.n_out() {
                for &v in b.vars() {
                    s.push((row0 + r, v));
                }
            }
        }
        s
    }
    fn jacobian_values(&self, w: &[f64], p: &[f64], values: &mut [f64]) {
        let mut k = 0;
        for (_, b) in &self.constraints {
            let len = b.n_out() * b.n_in();
            b.jacobian(w, p, &mut values[k..k + len]);
            k += len;
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = vec![];
        for b in &self.objective {
            packed_lower_pairs(b.vars(), &mut s);
        }
        for (_, b) in &self.constraints {
            packed_lower_pairs(b.vars(), &mut s);
        }
        s
    }
    fn hessian_values(&self, w: &[f64], p: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]) {
        let mut k = 0;
        let sig = [sigma];
        for b in &self.objective {
            let len = b.n_in() * (b.n_in() + 1) / 2;
            if sigma == 0.0 {
                values[k..k + len].fill(0.0);
            } else {
                b.hessian(w, p, &sig, &mut values[k..k + len]);
                for &i in b.doubled() {
                    values[k + i] *= 2.0;
                }
            }
            k += len;
        }
        for (row0, b) in &self.constraints {
            let len = b.n_in() * (b.n_in() + 1) / 2;
            b.hessian(
                w,
                p,
                &lambda[*row0..*row0 + b.n_out()],
                &mut values[k..k + len],
            );
            for &i in b.doubled() {
                values[k + i] *= 2.0;
            }
            k += len;
        }
    }

    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), NlpError> {
        if out.len() != self.np {
            return Err(NlpError::DimensionMismatch {
                what: "∂f/∂p output",
                expected: self.np,
                got: out.len(),
            });
        }
        out.fill(0.0);
        // sized for every block's parameters when it was added: no allocation here
        let mut s = self.scratch.borrow_mut();
        for b in &self.objective {
            let k = b.params().len();
            if k == 0 {
                continue;
            }
            b.param_jacobian(w, p, &mut s[..k]);
            for (i, &pk) in b.params().iter().enumerate() {
                out[pk] += s[i];
            }
        }
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        let mut s = vec![];
        for (row0, b) in &self.constraints {
            for r in 0..b.n_out() {
                for &k in b.params() {
                    s.push((row0 + r, k));
                }
            }
        }
        Ok(s)
    }
    fn constraint_parameter_jacobian_values(
        &self,
        w: &[f64],
        p: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        let expected: usize = self
            .constraints
            .iter()
            .map(|(_, b)| b.n_out() * b.params().len())
            .sum();
        if values.len() != expected {
            return Err(NlpError::DimensionMismatch {
                what: "∂g/∂p values",
                expected,
                got: values.len(),
            });
        }
        let mut k = 0;
        for (_, b) in &self.constraints {
            let len = b.n_out() * b.params().len();
            if len > 0 {
                b.param_jacobian(w, p, &mut values[k..k + len]);
            }
            k += len;
        }
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        let mut s = vec![];
        let blocks = self
            .objective
            .iter()
            .chain(self.constraints.iter().map(|(_, b)| b));
        for b in blocks {
            for &v in b.vars() {
                for &k in b.params() {
                    s.push((v, k));
                }
            }
        }
        Ok(s)
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        w: &[f64],
        p: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        let expected: usize = self
            .objective
            .iter()
            .chain(self.constraints.iter().map(|(_, b)| b))
            .map(|b| b.n_in() * b.params().len())
            .sum();
        if values.len() != expected {
            return Err(NlpError::DimensionMismatch {
                what: "∂²L/∂w∂p values",
                expected,
                got: values.len(),
            });
        }
        if lambda.len() != self.gl.len() {
            return Err(NlpError::DimensionMismatch {
                what: "∂²L/∂w∂p multipliers",
                expected: self.gl.len(),
                got: lambda.len(),
            });
        }
        let mut k = 0;
        let sig = [sigma];
        for b in &self.objective {
            let len = b.n_in() * b.params().len();
            if len > 0 {
                b.mixed_hessian(w, p, &sig, &mut values[k..k + len]);
            }
            k += len;
        }
        for (row0, b) in &self.constraints {
            let len = b.n_in() * b.params().len();
            if len > 0 {
                b.mixed_hessian(
                    w,
                    p,
                    &lambda[*row0..*row0 + b.n_out()],
                    &mut values[k..k + len],
                );
            }
            k += len;
        }
        Ok(())
    }
}
