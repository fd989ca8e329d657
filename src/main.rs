//! The `rangefit` command line: a thin layer over the library. Each
//! subcommand lives in its own file under `src/cmd/`.

use clap::{Parser, Subcommand};
use rangefit::cmd;

/// Range-only localisation of a seafloor target from Wave Glider acoustic
/// ranges, with the range-error model of Masmitja et al.
#[derive(Parser)]
#[command(name = "rangefit", version, about, long_about = None)]
struct Cli {
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Locate the target of a mission and write a report folder.
    #[command(long_about = cmd::analyse::ABOUT)]
    Analyse(cmd::analyse::AnalyseArgs),
    /// Show what was read from a log and a track, without solving.
    #[command(long_about = cmd::inspect::ABOUT)]
    Inspect(cmd::inspect::InspectArgs),
    /// The paper's error model: predicted range sigma per source.
    Model(cmd::model::ModelArgs),
    /// Write a synthetic mission with known truth in the real formats.
    Simulate(cmd::simulate::SimulateArgs),
    /// Compare report folders side by side (e.g. deep against shallow).
    #[command(long_about = cmd::compare::ABOUT)]
    Compare(cmd::compare::CompareArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Analyse(a) => cmd::analyse::run(a, cli.quiet),
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Model(a) => cmd::model::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Compare(a) => cmd::compare::run(a, cli.quiet),
    };
    if let Err(e) = result {
        eprintln!(
            "rangefit: {}",
            rangefit::report::escape::terminal_message(&e.to_string())
        );
        std::process::exit(e.exit_code());
    }
}
