//! The `blimpsim` binary's modules: [`args`] (what the user may type) and
//! [`commands`] (what each subcommand does with the library).

pub mod args;
pub mod commands;
