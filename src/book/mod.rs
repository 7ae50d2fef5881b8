//! The book's own preprocessor: it expands the value, claim and chapter-quote tags from the
//! committed results and then pre-renders the math with KaTeX. `rlbook book` registers it in
//! process; plain `mdbook build book` runs it as the command `rlbook preprocess` (book.toml), so
//! both give the same pages.

pub mod preprocessor;
pub mod prose;
pub mod tags;

pub use preprocessor::Preprocessor;
