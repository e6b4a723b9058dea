//! The `metrograph` binary: everything happens in [`metrograph::cli`].

fn main() -> std::process::ExitCode {
    metrograph::cli::main()
}
