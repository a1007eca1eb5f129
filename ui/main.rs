//! The `spreadscope` command line (INTERFACE.md).

mod cli;
mod explorer;
mod live_spread;
mod loglines;

fn main() {
    std::process::exit(cli::main());
}
