//! The allocation tests of sins-core: one binary of its own, whose global allocator counts
//! the allocations of each thread (`sins_testkit::alloc`), so that a test fails if anything
//! it measures allocates.

mod align;
mod lsq;
mod procedure;

#[global_allocator]
static GLOBAL: sins_testkit::alloc::Counting = sins_testkit::alloc::Counting;
