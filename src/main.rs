//! The `navrl` binary: parse the command line, run the library, report errors.

use clap::Parser;

fn main() {
    // Before any thread exists: the Vulkan loader prints errors on headless machines otherwise.
    navrl::render::wgpu::ensure_xdg_runtime_dir();
    // `navrl ... | head`: a closed pipe ends the program quietly, as for any Unix tool,
    // instead of println!'s "failed printing to stdout" panic.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = navrl::cli::Cli::parse();
    if let Err(err) = navrl::cli::run(cli) {
        eprintln!("error: {err:#}");
        std::process::exit(2);
    }
}
