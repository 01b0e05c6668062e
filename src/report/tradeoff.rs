//! The `tradeoff` report (see its issue); filled in by its implementation.
