//! Criterion benchmarks of the bahn workspace live in `benches/`; this library is empty on purpose.
