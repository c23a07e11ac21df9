//! `swerve man`: manual pages in roff, generated from the same clap definitions as `--help`
//! (clap_mangen): `swerve.1` and one page per subcommand (`swerve-doctor.1`,
//! `swerve-profile-new.1`, …).

// Doc comments here are clap's --help text: no Markdown.
#![allow(clippy::doc_markdown)]

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, CommandFactory};

/// Write the manual pages: swerve(1) on stdout, or every page into a directory with --out.
///
/// Install them for `man swerve` and `man swerve-doctor`:
///   swerve man --out ~/.local/share/man/man1
#[derive(Debug, Clone, Args)]
pub struct ManArgs {
    /// Write swerve.1 and one page per subcommand (swerve-doctor.1, …) into DIR (created if
    /// missing) instead of printing swerve.1.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

pub fn run(args: &ManArgs) -> Result<u8> {
    let cmd = super::Cli::command();
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        clap_mangen::generate_to(cmd, dir)
            .with_context(|| format!("cannot write the pages into {}", dir.display()))?;
        eprintln!("wrote the manual pages into {}", dir.display());
    } else {
        let mut out = Vec::new();
        clap_mangen::Man::new(cmd)
            .render(&mut out)
            .context("cannot render the manual page")?;
        std::io::Write::write_all(&mut std::io::stdout().lock(), &out)
            .context("cannot write the manual page")?;
    }
    Ok(super::EXIT_OK)
}
