//! The `rmplan` command line. Errors are one line on stderr and exit code 2.

mod cli;

fn main() {
    std::process::exit(cli::run());
}
