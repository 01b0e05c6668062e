//! The `bench` report (see its issue); filled in by its implementation.
