//! The `simucap` binary: a thin shell over `simucap-cli` (ripgrep-style: logic lives in `crates/`).
fn main() -> std::process::ExitCode {
    simucap_cli::main()
}
