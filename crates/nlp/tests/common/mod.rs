//! Shared test helpers: a macro that turns a dense, scalar-generic problem
//! statement into a `BlockProblem` (exact derivatives through num-dual).
#![allow(dead_code)]

pub use bahn_nlp::dual::{BlockProblem, DenseBlock};
pub use num_dual::DualNum;

pub const INF: f64 = f64::INFINITY;

/// A test problem with its published optimal objective.
pub struct Fixture {
    pub name: &'static str,
    pub problem: BlockProblem,
    pub f_star: f64,
    pub convex_qp: bool,
}

/// `nlp!(N, x0, lower, upper, |x| objective, [ (lo, hi, |x| g), ... ])`
#[macro_export]
macro_rules! nlp {
    ($n:literal, $x0:expr, $lb:expr, $ub:expr, |$x:ident| $obj:expr, [$( ($clo:expr, $chi:expr, |$cx:ident| $cexpr:expr) ),* $(,)?]) => {{
        struct Obj;
        impl $crate::common::DenseBlock<$n> for Obj {
            fn num_outputs(&self) -> usize { 1 }
            #[allow(unused_variables)]
            fn eval<T: $crate::common::DualNum<Primitive = f64> + Copy>(&self, $x: &[T; $n], _p: &[f64], out: &mut [T]) {
                #[allow(unused)]
                let c = |v: f64| T::from(v);
                out[0] = $obj;
            }
        }
        struct Cons;
        impl $crate::common::DenseBlock<$n> for Cons {
            fn num_outputs(&self) -> usize { 0 $( + { let _ = stringify!($cexpr); 1 } )* }
            #[allow(unused_variables, unused_mut, unused_assignments)]
            fn eval<T: $crate::common::DualNum<Primitive = f64> + Copy>(&self, x: &[T; $n], _p: &[f64], out: &mut [T]) {
                #[allow(unused)]
                let c = |v: f64| T::from(v);
                let mut k = 0;
                $( { let $cx = x; out[k] = $cexpr; k += 1; } )*
            }
        }
        let vars: [usize; $n] = core::array::from_fn(|i| i);
        let mut bp = $crate::common::BlockProblem::new($n, 0);
        let lb: [f64; $n] = $lb;
        let ub: [f64; $n] = $ub;
        for i in 0..$n { bp.set_bounds(i, lb[i], ub[i]).unwrap(); }
        bp.set_initial_point(&$x0).unwrap();
        bp.add_objective(Obj, vars).unwrap();
        let lo: Vec<f64> = vec![$($clo),*];
        let hi: Vec<f64> = vec![$($chi),*];
        if !lo.is_empty() {
            bp.add_constraint(Cons, vars, &lo, &hi).unwrap();
        }
        bp
    }};
}
