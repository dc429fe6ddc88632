//! `casx logic`: the built-in logic configurations.

use clap::Subcommand;

/// Subcommands of `casx logic`.
#[derive(Debug, Subcommand)]
pub enum LogicCommand {
    /// List the built-in presets.
    List,
    /// Print a preset's TOML configuration (with comments), e.g. `casx logic show hcas-v6 > my.toml`.
    Show {
        /// The preset name.
        name: String,
    },
}

/// Run `casx logic`.
pub fn run(cmd: LogicCommand) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match cmd {
        LogicCommand::List => {
            for p in casx_logics::presets::PRESETS {
                let config = casx_logics::presets::preset_config(p.name)?;
                writeln!(out, "{:<16} {:<10} {}", p.name, config.kind(), p.summary)?;
            }
        }
        LogicCommand::Show { name } => {
            let preset = casx_logics::presets::preset(&name)?;
            out.write_all(preset.toml.as_bytes())?;
        }
    }
    Ok(())
}
