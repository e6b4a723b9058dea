//! The `metrograph` binary: everything happens in [`metrograph::cli`].

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    metrograph::cli::main()
}
