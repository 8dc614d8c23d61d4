//! The `ringpack` command line (see [`ringpack::cli`]).

fn main() -> std::process::ExitCode {
    ringpack::cli::main()
}
