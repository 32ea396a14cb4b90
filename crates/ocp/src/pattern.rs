//! Sparsity patterns of the Hessian of the Lagrangian.

use std::collections::HashMap;

/// Lower-triangular sparsity pattern with an index per entry.
#[derive(Default)]
pub(crate) struct Pattern {
    map: HashMap<(usize, usize), usize>,
    pub(crate) entries: Vec<(usize, usize)>,
}

impl Pattern {
    pub(crate) fn index(&mut self, a: usize, b: usize) -> usize {
        let key = if a >= b { (a, b) } else { (b, a) };
        let entries = &mut self.entries;
        *self.map.entry(key).or_insert_with(|| {
            entries.push(key);
            entries.len() - 1
        })
    }
}
