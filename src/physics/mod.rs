//! The elements of the ring-pack model and its inputs. No solver, no I/O.

pub mod engine;
