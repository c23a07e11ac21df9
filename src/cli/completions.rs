//! `swerve completions SHELL`: the shell completion script, generated from the same clap
//! definitions as `--help` (clap_complete), so it never falls behind the flags.

// Doc comments here are clap's --help text: no Markdown.
#![allow(clippy::doc_markdown)]

use anyhow::{Context, Result};
use clap::{Args, CommandFactory};
use clap_complete::Shell;

/// Print the shell completion script for bash, zsh, fish, powershell or elvish on stdout.
///
/// Install it where your shell looks (see README, "Install"):
///   swerve completions bash > ~/.local/share/bash-completion/completions/swerve
///   swerve completions zsh > ~/.zfunc/_swerve    (with fpath+=(~/.zfunc) before compinit)
///   swerve completions fish > ~/.config/fish/completions/swerve.fish
///   swerve completions powershell >> $PROFILE
#[derive(Debug, Clone, Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: Shell,
}

pub fn run(args: &CompletionsArgs) -> Result<u8> {
    let mut cmd = super::Cli::command();
    // Into memory first: clap_complete panics when its writer fails (a closed pipe).
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "swerve", &mut script);
    std::io::Write::write_all(&mut std::io::stdout().lock(), &script)
        .context("cannot write the completion script")?;
    Ok(super::EXIT_OK)
}
