//! The `spreadscope` command line (INTERFACE.md): `spreadscope_ui::cli`.

fn main() {
    std::process::exit(spreadscope_ui::cli::main());
}
