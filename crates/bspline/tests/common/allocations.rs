//! The allocation count of the workspace's allocation tests (`tests/allocations.rs` of each
//! crate include this file; bahn-bspline is the bottom of the stack): the heap
//! allocations of the calling thread while a closure runs, counted by the global allocator
//! of `allocation-counter`, which a test binary gets by using that crate.

/// Heap allocations of this thread while `f` runs, after checking that the counter is the
/// binary's allocator (it sees the one allocation of a `vec![1.0]`).
pub fn allocations(f: impl FnOnce()) -> u64 {
    let one = allocation_counter::measure(|| {
        std::hint::black_box(vec![1.0_f64]);
    });
    assert_eq!(
        one.count_total, 1,
        "allocation-counter is not the allocator"
    );
    allocation_counter::measure(f).count_total
}
