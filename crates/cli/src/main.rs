//! `drivecycle`: raw vehicle logs → drive cycles → what an EV does on them.

mod cmd;
mod exit;
mod output;
mod term;

use std::process::ExitCode;

use clap::{Args, CommandFactory, Parser, Subcommand};

#[derive(Parser)]
#[command(name = "drivecycle", version, about, long_about = None)]
struct Cli {
    /// Print nothing on stderr but errors: no progress, notes or warnings.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Also print each stage's record and timings on stderr, even when it is not a terminal.
    #[arg(short, long, global = true)]
    verbose: bool,
    #[command(subcommand)]
    command: Command,
}

// Each command group lives in its own module under `cmd/` and is flattened in here.
#[derive(Subcommand)]
enum Command {
    #[command(flatten)]
    Cycles(cmd::cycles::Commands),
    #[command(flatten)]
    Cycle(cmd::cycle::Commands),
    #[command(flatten)]
    Ingest(cmd::ingest::Commands),
    #[command(flatten)]
    Sim(cmd::sim::Commands),
    #[command(flatten)]
    Report(cmd::report::Commands),
    #[command(flatten)]
    Run(cmd::run::Commands),
    #[command(flatten)]
    Ulog(cmd::ulog::Commands),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) on stdout.
    Completions(CompletionsArgs),
    /// Print the man page (roff) on stdout: `drivecycle man > drivecycle.1; man -l drivecycle.1`.
    Man,
}

#[derive(Args)]
struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // Help and --version are not errors; everything else clap refuses is a usage error.
            let usage = e.use_stderr();
            let _ = e.print();
            return ExitCode::from(if usage { exit::USAGE } else { exit::OK });
        }
    };
    term::set_level(match (cli.quiet, cli.verbose) {
        (true, _) => term::Level::Quiet,
        (_, true) => term::Level::Verbose,
        _ => term::Level::Normal,
    });
    if let Err(e) = output::clean_up_on_signals() {
        return exit::code(Err(e));
    }
    exit::code(match cli.command {
        Command::Cycles(c) => c.run(),
        Command::Cycle(c) => c.run(),
        Command::Ingest(c) => c.run(),
        Command::Sim(c) => c.run(),
        Command::Report(c) => c.run(),
        Command::Run(c) => c.run(),
        Command::Ulog(c) => c.run(),
        Command::Completions(a) => completions(a.shell),
        Command::Man => man(),
    })
}

fn completions(shell: clap_complete::Shell) -> anyhow::Result<()> {
    let mut cmd = Cli::command();
    let mut out = std::io::stdout().lock();
    clap_complete::generate(shell, &mut cmd, "drivecycle", &mut out);
    Ok(())
}

/// The man page of `drivecycle` with a section per command, and the exit codes.
fn man() -> anyhow::Result<()> {
    let cmd = Cli::command();
    let page = clap_mangen::Man::new(cmd.clone());
    let mut out = std::io::stdout().lock();
    page.render_title(&mut out)?;
    page.render_name_section(&mut out)?;
    page.render_synopsis_section(&mut out)?;
    page.render_description_section(&mut out)?;
    page.render_options_section(&mut out)?;
    page.render_subcommands_section(&mut out)?;
    render_exit_status(&mut out)?;
    page.render_version_section(&mut out)?;
    Ok(())
}

fn render_exit_status(out: &mut impl std::io::Write) -> std::io::Result<()> {
    writeln!(out, ".SH \"EXIT STATUS\"")?;
    for (code, what) in [
        (exit::OK, "Success (a closed stdout included)."),
        (exit::FAILED, "The command failed: an input it cannot read or use, a check that refused, an I/O error."),
        (exit::USAGE, "Wrong command line: unknown flag or command, missing or malformed value."),
        (exit::PARTIAL, "Part of a batch failed: ingest wrote the traces it could; the summary lists the rest."),
    ] {
        writeln!(out, ".TP\n{code}\n{what}")?;
    }
    writeln!(
        out,
        ".TP\n{}+N\nKilled by signal N (130: SIGINT, 143: SIGTERM); temporary files removed.",
        exit::SIGNAL_BASE
    )
}
