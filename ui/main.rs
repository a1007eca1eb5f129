//! The `spreadscope` command line (INTERFACE.md).

mod cli;
mod explorer;
mod live_spread;

fn main() {
    std::process::exit(cli::main());
}
