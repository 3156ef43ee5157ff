//! `talus completions SHELL`: the shell's completion script for the `talus` command, made by
//! clap_complete from the command's own definition (so it always knows every subcommand and
//! option), printed on stdout.

use std::io::Write;

pub use clap_complete::Shell;

/// How to install the script, per shell (the text of `talus completions --help`).
pub const INSTALL: &str = concat!(
    "Install (then open a new shell):\n",
    "  bash:\n",
    "    talus completions bash > ~/.local/share/bash-completion/completions/talus\n",
    "  zsh (with fpath=(~/.zfunc $fpath) before compinit in ~/.zshrc):\n",
    "    talus completions zsh > ~/.zfunc/_talus\n",
    "  fish:\n",
    "    talus completions fish > ~/.config/fish/completions/talus.fish\n",
    "  powershell (a line of $PROFILE):\n",
    "    talus completions powershell | Out-String | Invoke-Expression\n",
    "  elvish (a line of ~/.config/elvish/rc.elv):\n",
    "    eval (talus completions elvish | slurp)",
);

/// Writes the completion script of `cmd` (named `talus`) for `shell` to stdout.
///
/// # Errors
/// Standard output cannot be written.
pub fn print(shell: Shell, cmd: &mut clap::Command) -> anyhow::Result<()> {
    let mut script = Vec::new();
    clap_complete::generate(shell, cmd, "talus", &mut script);
    let mut out = std::io::stdout().lock();
    out.write_all(&script)?;
    out.flush()?;
    Ok(())
}
