//! The num-dual plumbing shared by the transcriptions: seeding inputs, reading dense Jacobian
//! rows and the Hessian of a weighted sum of outputs.

#[cfg(test)]
use num_dual::Dual2SVec64;
use num_dual::DualSVec64;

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

pub(crate) use bahn_nlp::dual::{
    hessian_by_pairs, hessian_by_pairs_where, jacobian_by_columns, jacobian_by_columns_where,
    output_hessians_by_pairs_where,
};
