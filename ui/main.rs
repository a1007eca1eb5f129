//! The `spreadscope` command line (INTERFACE.md).

mod cli;

fn main() {
    std::process::exit(cli::main());
}
