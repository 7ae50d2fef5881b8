//! The book's own preprocessor: it numbers the figures and links them to their data and code,
//! expands the value, claim and chapter-quote tags from the committed results, stamps every
//! page with the commit it was built from, and then pre-renders the math with KaTeX. `rlbook book` registers it in
//! process; plain `mdbook build book` runs it as the command `rlbook preprocess` (book.toml), so
//! both give the same pages.

pub mod code_pages;
pub mod data_pages;
pub mod evidence;
pub mod figures;
pub mod generated;
pub mod math;
pub mod preprocessor;
pub mod prose;
pub mod references;
pub mod regenerate;
pub mod scan;
pub mod stamp;
pub mod tags;
pub mod wording;

pub use preprocessor::Preprocessor;
