//! Stopping on SIGINT / SIGTERM: the handler a command installs, and the error it returns once
//! its outputs are written.

use anyhow::{Context, Result};

/// The error a command returns after SIGINT or SIGTERM stopped it with its outputs written:
/// the process exits with 128 + the signal's number (130, 143), as a shell reports a process
/// the signal ended.
#[derive(Debug)]
pub struct Stopped {
    pub signal: i32,
    pub what: String,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {}",
            synmove::sim::interrupt::name(self.signal),
            self.what
        )
    }
}

impl std::error::Error for Stopped {}

/// Installs the SIGINT / SIGTERM handler of a command that stops at its next consistent point
/// (`run`, `sweep`).
pub fn install_interrupt() -> Result<()> {
    synmove::sim::interrupt::install().context("cannot install the SIGINT/SIGTERM handler")
}

/// `Err(Stopped)` when a stop was asked for during the command.
pub fn check_stopped(what: impl FnOnce() -> String) -> Result<()> {
    match synmove::sim::interrupt::pending() {
        Some(signal) => Err(Stopped {
            signal,
            what: what(),
        }
        .into()),
        None => Ok(()),
    }
}
