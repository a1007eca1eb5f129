//! The `spreadscope` command line (INTERFACE.md) and the live explorer, on the library.
//! The binary (main.rs) is `cli::main`; the explorer's tests import [`explorer`] and
//! [`live_spread`] from here.

pub mod cli;
pub mod explorer;
pub mod live_spread;
mod loglines;
