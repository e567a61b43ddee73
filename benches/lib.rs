//! Shared set-up for the criterion benchmarks (`cargo bench` from the workspace root).
