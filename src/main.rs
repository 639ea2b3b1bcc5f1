//! The `rmplan` command line. Errors are one line on stderr and exit code 2.

// `!(x > 0.0)` on purpose: it refuses NaN where `x <= 0.0` would let it through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod cli;

fn main() {
    // Rust ignores SIGPIPE, so a closed pipe (`rmplan bench --help | head`) would make the next print panic: end
    // quietly instead, as other command-line tools do.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // A full disk behind standard output makes a print panic: say so in one line, exit code 2.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload.downcast_ref::<String>().map(String::as_str).or(payload.downcast_ref::<&str>().copied());
        if let Some(reason) = message.and_then(|m| m.strip_prefix("failed printing to stdout: ")) {
            eprintln!("error: cannot write the output: {reason}");
            std::process::exit(2);
        }
        default_hook(info);
    }));
    std::process::exit(cli::run());
}
