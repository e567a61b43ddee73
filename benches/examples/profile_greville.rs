//! Greville's pseudo-inverse of eq. (13)'s 15 × 8 design (as `bounds/greville_15x8`), many
//! times, for instruction counts:
//! `valgrind --tool=callgrind target/profiling/examples/profile_greville 10000`.
//!
//! Argument: the number of runs (default 10 000).

use std::hint::black_box;

use sins_benches::paper_h;
use sins_core::lsq::{default_tolerance, greville};

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    let (_, h2, _, _) = paper_h();
    let mut rank = 0;
    for _ in 0..runs {
        let g = greville(black_box(&h2), default_tolerance::<15, 8>()).expect("finite design");
        rank += g.rank;
    }
    println!("{runs} runs, rank sum {rank}");
}
