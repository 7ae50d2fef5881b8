//! TD prediction on random-walk chains.
