//! The integration tests of sins-core, one binary with a module per subject.

mod batch;
mod lsq_props;
mod physical_ranges;
mod procedure;
mod two_vector_props;
