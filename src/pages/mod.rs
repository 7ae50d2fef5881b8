//! Generated pages: tables the book shows that are rendered at build time from the sections'
//! results (through [`crate::results::Section`] and each section's values), never typed and
//! never written into the book's sources. The book preprocessor expands their tags.

pub mod methods;
pub mod threshold;
pub mod timings;
