//! `bearing-transfer completions SHELL` and `bearing-transfer man`: shell completions and
//! man pages generated from the command line's own clap definition.

use clap::CommandFactory;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

#[derive(Debug, clap::Args)]
pub struct ManArgs {
    /// Write `bearing-transfer.1` and one page per subcommand (`bearing-transfer-serve.1`,
    /// …) into this directory, instead of the main page to stdout.
    #[arg(long)]
    out_dir: Option<PathBuf>,
}

/// Prints the completion script for `args.shell` on stdout, e.g.
/// `bearing-transfer completions bash > /etc/bash_completion.d/bearing-transfer`.
pub fn completions(args: CompletionsArgs) -> anyhow::Result<()> {
    let mut command = super::Cli::command();
    let name = command.get_name().to_owned();
    let mut out = Vec::new();
    clap_complete::generate(args.shell, &mut command, name, &mut out);
    super::write_stdout(&out)
}

/// Writes the man page(s).
pub fn man(args: ManArgs) -> anyhow::Result<()> {
    let command = super::Cli::command();
    match args.out_dir {
        None => {
            let mut out = Vec::new();
            clap_mangen::Man::new(command).render(&mut out)?;
            super::write_stdout(&out)
        }
        Some(dir) => {
            std::fs::create_dir_all(&dir)?;
            clap_mangen::generate_to(command, &dir)?;
            let mut err = std::io::stderr();
            writeln!(err, "man pages written to {}", dir.display())?;
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_man_page_names_every_subcommand_and_completions_know_their_flags() {
        let mut page = Vec::new();
        clap_mangen::Man::new(super::super::Cli::command())
            .render(&mut page)
            .unwrap();
        let page = String::from_utf8(page).unwrap();
        assert!(
            page.starts_with(".ie") || page.contains(".TH bearing-transfer"),
            "{page}"
        );
        for sub in ["serve", "token", "convert", "completions", "man"] {
            assert!(page.contains(sub), "no {sub} in the man page");
        }
        let mut script = Vec::new();
        let mut command = super::super::Cli::command();
        clap_complete::generate(
            clap_complete::Shell::Bash,
            &mut command,
            "bearing-transfer",
            &mut script,
        );
        let script = String::from_utf8(script).unwrap();
        assert!(
            script.contains("--data-dir"),
            "bash completion lacks --data-dir"
        );
        assert!(
            script.contains("--create-database"),
            "bash completion lacks token's flag"
        );
    }
}
