//! Command-line front end: argument parsing and dispatch. Each subcommand lives in its own file; all numbers
//! come from the library.

mod args;
mod bench;
mod dataset;
mod export;
mod info;
mod iso;
mod plan;
mod plot;
mod plot_runs;
mod rm;
mod train;
mod view;

use clap::{Parser, Subcommand};

/// Exit code for every user-facing error (bad input, unreadable files, infeasible requests).
pub const EXIT_ERROR: i32 = 2;

#[derive(Parser)]
#[command(
    name = "rmplan",
    version,
    about = "Reflected-mass-aware motion planning for robot arms",
    arg_required_else_help = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
#[allow(clippy::large_enum_variant)] // parsed once per run
enum Command {
    /// Reflected mass at one configuration or along a trajectory.
    Rm(rm::RmArgs),
    /// ISO/TS 15066 transient-contact speed limits per body region from the reflected mass.
    Iso15066(iso::IsoArgs),
    /// The chain that rmplan builds from a URDF: joints, limits, moving masses.
    Info(info::InfoArgs),
    /// Plan a motion that minimises (or maximises) RM: OMPL's RRT*, the diffusion model, or CLIK along a line.
    Plan(plan::PlanArgs),
    /// Benchmark the planners: the paper task over many seeds, task sets, the diffusion planners, the objective's cost.
    Bench(bench::BenchArgs),
    /// Training data for the diffusion planner: IK trajectories between ISO 9283 cube points.
    Dataset(dataset::DatasetArgs),
    /// Train the diffusion planner's model on a data set.
    Train(train::TrainArgs),
    /// Write a plan (`plan --out`) in a format robot stacks read: ROS 2 JointTrajectory, MoveIt RobotTrajectory,
    /// URScript, CSV.
    Export(export::ExportArgs),
    /// An animated view of plans, side by side: one HTML file that opens offline.
    View(view::ViewArgs),
}

/// Parse, run, and turn any error into one line on stderr.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                return 0;
            }
            // `rmplan` alone (or a subcommand group without its command): the usage, then a non-zero exit.
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                eprint!("{e}");
                return EXIT_ERROR;
            }
            eprintln!("{}", one_line_clap_error(&e.to_string()));
            return EXIT_ERROR;
        }
    };
    let result = match cli.command {
        Command::Rm(a) => rm::run(&a),
        Command::Iso15066(a) => iso::run(&a),
        Command::Info(a) => info::run(&a),
        Command::Plan(a) => plan::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Dataset(a) => dataset::run(&a),
        Command::Train(a) => train::run(&a),
        Command::Export(a) => export::run(&a),
        Command::View(a) => view::run(&a),
    };
    match result {
        Ok(()) => 0,
        // The library's messages name no flags; add the one that fixes it.
        Err(e @ rmplan::Error::AmbiguousTip { .. }) => {
            eprintln!("error: {e} with --tip");
            EXIT_ERROR
        }
        // A check that ran and found a limit exceeded: exit 1, as a test that failed.
        Err(rmplan::Error::LimitExceeded(message)) => {
            eprintln!("{message}");
            1
        }
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_ERROR
        }
    }
}

/// clap's messages span several lines (usage, tips); keep the message itself on one line.
fn one_line_clap_error(text: &str) -> String {
    let mut parts = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with("Usage:") || line.starts_with("For more information") {
            break;
        }
        if !line.is_empty() && !line.starts_with("tip:") {
            parts.push(line);
        }
    }
    parts.join(" ")
}

#[cfg(test)]
mod tests {
    #[test]
    fn clap_errors_fold_to_one_line() {
        let text = "error: the following required arguments were not provided:\n  --robot <URDF>\n\nUsage: rmplan rm --robot <URDF>\n\nFor more information, try '--help'.\n";
        assert_eq!(
            super::one_line_clap_error(text),
            "error: the following required arguments were not provided: --robot <URDF>"
        );
    }
}
