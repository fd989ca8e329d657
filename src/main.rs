//! The `rangefit` command line: a thin layer over the library. Each
//! subcommand lives in its own file under `src/cmd/`; clap is the binary's
//! business alone.

mod cmd;

use clap::{Parser, Subcommand};

/// What `rangefit --help` says about exit codes (see `rangefit::error`).
const EXIT_CODES: &str = "Exit codes: 0 success; 1 the data cannot give a trustworthy answer;
2 bad input or usage; 3 an I/O or internal failure.";

/// Range-only localisation of a seafloor target from Wave Glider acoustic
/// ranges, with the range-error model of Masmitja et al.
#[derive(Parser)]
#[command(name = "rangefit", version, about, long_about = None, after_help = EXIT_CODES)]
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
    #[command(long_about = cmd::analyse::ABOUT, after_long_help = cmd::analyse::EXAMPLES)]
    Analyse(cmd::analyse::AnalyseArgs),
    /// Show what was read from a log and a track, without solving.
    #[command(long_about = cmd::inspect::ABOUT, after_long_help = cmd::inspect::EXAMPLES)]
    Inspect(cmd::inspect::InspectArgs),
    /// The paper's error model: predicted range sigma per source.
    #[command(after_long_help = cmd::model::EXAMPLES)]
    Model(cmd::model::ModelArgs),
    /// Write a synthetic mission with known truth in the real formats.
    #[command(after_long_help = cmd::simulate::EXAMPLES)]
    Simulate(cmd::simulate::SimulateArgs),
    /// Compare report folders side by side (e.g. deep against shallow).
    #[command(long_about = cmd::compare::ABOUT, after_long_help = cmd::compare::EXAMPLES)]
    Compare(cmd::compare::CompareArgs),
}

/// The likely slip `--lever-arm 0 0 7` (space-separated), which clap would
/// report as "unexpected argument '0'": a message naming the option and
/// its comma-separated form instead.
fn list_slip(args: &[String]) -> Option<String> {
    let forms = [
        ("--lever-arm-m", "F,S,D", "0,0,7"),
        ("--lever-arm", "F,S,D", "0,0,7"),
        ("--origin", "LAT,LON[,H]", "36.7,-122.1"),
    ];
    let number = |s: &String| s.parse::<f64>().is_ok();
    args.windows(3).find_map(|w| {
        let (flag, form, example) = forms.iter().find(|f| f.0 == w[0])?;
        (number(&w[1]) && !w[1].contains(',') && number(&w[2])).then(|| {
            format!(
                "{flag} takes one value {form}, comma-separated without spaces (e.g. {flag} {example}), not separate numbers"
            )
        })
    })
}

fn main() {
    let argv: Vec<String> = std::env::args().collect();
    if let Some(m) = list_slip(&argv) {
        eprintln!("rangefit: usage: {m}");
        std::process::exit(rangefit::error::EXIT_USAGE);
    }
    let cli = Cli::parse();
    let q = cli.quiet;
    let result = match &cli.command {
        Command::Analyse(a) => cmd::analyse::run(a, q),
        Command::Inspect(a) => cmd::inspect::run(a, q),
        Command::Model(a) => cmd::model::run(a, q),
        Command::Simulate(a) => cmd::simulate::run(a, q),
        Command::Compare(a) => cmd::compare::run(a, q),
    };
    if let Err(e) = result {
        // A signal's handler removed the report's folder under the writers:
        // the process ends by that signal in a moment, as the signal asked.
        // (Bounded: should the signal not end it, the error's code does.)
        if rangefit::report::atomic::signals::terminating() {
            std::thread::sleep(std::time::Duration::from_secs(10));
        }
        eprintln!(
            "rangefit: {}",
            rangefit::report::escape::terminal_message(&e.to_string())
        );
        std::process::exit(e.exit_code());
    }
}
