//! `casx`: the command-line tool. A thin layer: it parses arguments into validated
//! configurations and calls the library crates. Exit codes: 0 success, 2 error.
#![forbid(unsafe_code)]

use casx_cli::cmd;

use clap::{Parser, Subcommand};

/// Design and evaluate MDP-based aircraft collision avoidance logics of the ACAS X family.
#[derive(Debug, Parser)]
#[command(name = "casx", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the whole study of the paper and write a report.
    Study(cmd::study::StudyArgs),
    /// Sweep a logic's settings: its safety-versus-alerting trade-off.
    Sweep(cmd::sweep::SweepArgs),
    /// Solve a logic's MDP into a Q table.
    Solve(cmd::solve::SolveArgs),
    /// Query a solved table: advisories and Q values for many states.
    Policy(cmd::policy::PolicyArgs),
    /// Built-in logic configurations.
    #[command(subcommand)]
    Logic(cmd::logic::LogicCommand),
    /// Inspect or export a Q table file.
    #[command(subcommand)]
    Table(cmd::table::TableCommand),
    /// Generate, inspect and export encounter sets.
    #[command(subcommand)]
    Encounters(cmd::encounters::EncountersCommand),
    /// Fly an encounter set with logics in the loop.
    Simulate(cmd::simulate::SimulateArgs),
    /// Fly one encounter with logics in the loop and draw it (SVG and an HTML page).
    Trace(cmd::trace::TraceArgs),
    /// Search encounters for their most likely NMACs (adaptive stress testing).
    Stress(cmd::stress::StressArgs),
    /// Merge the per-encounter CSV files of a sharded simulation.
    Merge(cmd::merge::MergeArgs),
    /// The probabilistic pilot-response system model (paper Table 4).
    PilotResponse(cmd::pilot_response::PilotResponseArgs),
    /// Measure interpolation and solver throughput.
    Bench(cmd::bench::BenchArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Study(args) => cmd::study::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Solve(args) => cmd::solve::run(args),
        Command::Policy(args) => cmd::policy::run(args),
        Command::Logic(args) => cmd::logic::run(args),
        Command::Table(args) => cmd::table::run(args),
        Command::Encounters(args) => cmd::encounters::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Trace(args) => cmd::trace::run(args),
        Command::Stress(args) => cmd::stress::run(args),
        Command::Merge(args) => cmd::merge::run(args),
        Command::PilotResponse(args) => cmd::pilot_response::run(args),
        Command::Bench(args) => cmd::bench::run(args),
    };
    // What is still buffered goes out now, so a closed stdout is seen here and not lost at exit.
    let result = result.and_then(|()| {
        use std::io::Write as _;
        std::io::stdout().flush().map_err(anyhow::Error::from)
    });
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            if is_broken_pipe(&err) {
                // What a shell reports for a command ended by SIGPIPE (128 + 13), quietly.
                return std::process::ExitCode::from(141);
            }
            casx_cli::output::note_line(&format!("error: {err:#}"));
            std::process::ExitCode::from(2)
        }
    }
}

/// A closed stdout (`casx ... | head`) ends the command quietly, not with an error message.
fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
