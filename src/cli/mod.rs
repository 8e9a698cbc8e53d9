//! The command line's modules: [`args`] (what the user may type, shared
//! with `blimpsim-train`), [`commands`] (what each subcommand of `blimpsim`
//! does with the library), [`launch`] (running `blimpsim-train`) and
//! `train.rs` (`blimpsim-train`'s subcommands, compiled into that binary only).

pub mod args;
pub mod commands;
pub mod launch;
