//! The num-dual plumbing shared by the transcriptions: seeding inputs, reading dense Jacobian
//! rows and the Hessian of a weighted sum of outputs.

#[cfg(test)]
use num_dual::Dual2SVec64;
use num_dual::{Dual64, DualSVec64, HyperDual64};

/// `x` seeded for a first-order pass (direction `i` on input `i`).
pub(crate) fn seed1<const N: usize>(x: &[f64]) -> [DualSVec64<N>; N] {
    core::array::from_fn(|i| DualSVec64::from_re(x[i]).derivative(i))
}

/// `x` seeded for a second-order pass (the reference the structured derivatives are tested
/// against).
#[cfg(test)]
pub(crate) fn seed2<const N: usize>(x: &[f64]) -> [Dual2SVec64<N>; N] {
    core::array::from_fn(|i| Dual2SVec64::from_re(x[i]).derivative(i))
}

/// Dense Jacobian, row-major `outputs × N`.
pub(crate) fn jacobian_rows<const N: usize>(outputs: &[DualSVec64<N>], jac: &mut [f64]) {
    for (r, o) in outputs.iter().enumerate() {
        let row = &mut jac[r * N..(r + 1) * N];
        match &o.eps.0 {
            Some(d) => row.copy_from_slice(d.as_slice()),
            None => row.fill(0.0),
        }
    }
}

/// Dense Hessian (row-major `N × N`) of `Σ weights_o outputs_o`.
#[cfg(test)]
pub(crate) fn weighted_hessian<const N: usize>(
    outputs: &[Dual2SVec64<N>],
    weights: &[f64],
    hess: &mut [f64],
) {
    let mut acc = Dual2SVec64::<N>::from_re(0.0);
    for (o, &w) in outputs.iter().zip(weights) {
        if w != 0.0 {
            acc += *o * w;
        }
    }
    match &acc.v2.0 {
        Some(h) => {
            for r in 0..N {
                for c in 0..N {
                    hess[r * N + c] = h[(r, c)];
                }
            }
        }
        None => hess[..N * N].fill(0.0),
    }
}

/// Scratch of scalar-dual passes: the evaluation context, the seeded inputs and the outputs.
pub(crate) type ScalarPasses<C, S, const K: usize> = std::cell::RefCell<(C, [S; K], Vec<S>)>;

/// The dense Jacobian (row-major `m × n`) of `eval: x ↦ out` by `n` passes of the scalar dual
/// number `Dual64` (plain `Copy` values: much cheaper per pass than a vector dual through long
/// computations such as integrators). `x` is the seeded buffer, restored on return; `eval`
/// writes the `m = out.len()` outputs into `out`.
pub(crate) fn jacobian_by_columns<E>(
    x: &mut [Dual64],
    out: &mut [Dual64],
    jac: &mut [f64],
    mut eval: E,
) where
    E: FnMut(&[Dual64], &mut [Dual64]),
{
    let (n, m) = (x.len(), out.len());
    for a in 0..n {
        x[a].eps = 1.0;
        eval(x, out);
        for r in 0..m {
            jac[r * n + a] = out[r].eps;
        }
        x[a].eps = 0.0;
    }
}

/// The dense Hessian (row-major `n × n`) of `Σ weights_o out_o` by `n (n + 1) / 2` passes of
/// the scalar hyper-dual number (`∂²/∂x_a∂x_b` from seeds `ε₁ = e_a`, `ε₂ = e_b`); `eval`
/// writes the outputs into `out` (as many as `weights`).
pub(crate) fn hessian_by_pairs<E>(
    x: &mut [HyperDual64],
    out: &mut [HyperDual64],
    weights: &[f64],
    hess: &mut [f64],
    mut eval: E,
) where
    E: FnMut(&[HyperDual64], &mut [HyperDual64]),
{
    let n = x.len();
    for a in 0..n {
        for b in a..n {
            x[a].eps1 = 1.0;
            x[b].eps2 = 1.0;
            eval(x, out);
            let h: f64 = out
                .iter()
                .zip(weights)
                .filter(|(_, w)| **w != 0.0)
                .map(|(o, w)| o.eps1eps2 * w)
                .sum();
            hess[a * n + b] = h;
            hess[b * n + a] = h;
            x[a].eps1 = 0.0;
            x[b].eps2 = 0.0;
        }
    }
}
