//! The `stability` report (see its issue); filled in by its implementation.
