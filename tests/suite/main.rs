//! The integration tests, as one test binary: each file of this folder is one module (one
//! topic), so a change to `src/` links one test crate instead of one per file. The tests that
//! cannot share a process stay binaries of their own: `tests/memory.rs` installs a counting
//! global allocator.
//!
//! Test names carry their module (`cargo test --test suite env_fidelity::` runs one file's tests).

mod architecture;
mod book_html;
mod book_links;
mod book_listings;
mod book_out;
mod book_results;
mod book_tags;
mod claims;
mod cli;
mod counterexamples;
mod coverage;
mod crash_safety;
mod dp_13_5;
mod env_fidelity;
mod env_properties;
mod exploration_13_9;
mod figure_captions;
mod figures;
mod frames;
mod nn_gradcheck;
mod nn_torch;
mod ownership;
mod perf_files;
mod preprocessor_lock;
mod readers;
mod results_reproduce;
mod run_summary;
mod seeds_u64;
mod shards;
mod slurm_script;
mod snapshots;
mod streams;
mod tabular_13_6;
mod trivial_baselines;
mod trivial_section;
