//! Safe interrupts: SIGINT and SIGTERM ask a long computation to stop at its next consistent
//! point instead of killing the process mid-write.
//!
//! [`install`] replaces the default action of SIGINT and SIGTERM by a handler that only records
//! which signal came (an atomic store, async-signal-safe) and restores the default action, so
//! that a *second* signal ends the process at once. The computation polls [`pending`]:
//!
//! - the integration loop ([`crate::sim::run()`]) at every output sample, after recording it: an
//!   interrupted run ends there with [`crate::sim::SimError::Interrupted`] and the trace so far,
//!   like a fall (`end = "interrupted"` in its [`crate::sim::RunSummary`]);
//! - a sweep ([`crate::study::sweep::Grid::run_all`]) before it starts a run: the runs not started
//!   are skipped, the runs in flight end at their next sample and are not kept as finished rows.
//!
//! Any other long loop (a parameter identification, say) uses the same three calls: [`install`]
//! once in the command, [`pending`] at each point where it can stop with consistent outputs,
//! and [`exit_code`] for the process's status. Nothing in the library installs the handler: a
//! program that embeds synmove keeps its own signal handling, and may instead ask for a stop
//! with [`request`] (from another thread, a GUI's stop button).
//!
//! The flag is process-wide. A second signal after the first is not caught: files written
//! through [`crate::report::write_atomic`] are still never half-written (the target is only
//! ever replaced by a complete file), but a temporary file may remain beside it.

use std::sync::atomic::{AtomicI32, Ordering};

/// The signal number that asked for a stop, 0 while none has.
static PENDING: AtomicI32 = AtomicI32::new(0);

/// SIGINT's number (2 on every Unix).
pub const SIGINT: i32 = 2;
/// SIGTERM's number (15 on every Unix).
pub const SIGTERM: i32 = 15;

extern "C" fn on_signal(sig: libc::c_int) {
    PENDING.store(sig, Ordering::SeqCst);
    // SAFETY: `signal` is async-signal-safe; SIG_DFL is a valid disposition. A second signal of
    // this kind then ends the process as it would have without the handler.
    unsafe {
        libc::signal(sig, libc::SIG_DFL);
    }
}

/// Installs the handler for SIGINT and SIGTERM (module docs). Idempotent.
///
/// # Errors
/// The operating system's error when a handler cannot be installed.
pub fn install() -> std::io::Result<()> {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed `sigaction` is a valid "no flags, empty mask" value; the handler is
        // an `extern "C" fn(c_int)` that only does an atomic store and calls `signal`, both
        // async-signal-safe. SA_RESTART keeps interrupted system calls going.
        let rc = unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&raw mut action.sa_mask);
            libc::sigaction(sig, &raw const action, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// The signal that asked for a stop, if one has (its number: [`SIGINT`], [`SIGTERM`], or what
/// [`request`] was given).
#[must_use]
pub fn pending() -> Option<i32> {
    match PENDING.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Asks for a stop as if signal `sig` (non-zero) had come.
pub fn request(sig: i32) {
    PENDING.store(sig, Ordering::SeqCst);
}

/// Forgets a stop asked for (a program that carries on after an interrupted computation).
pub fn clear() {
    PENDING.store(0, Ordering::SeqCst);
}

/// The signal's name (`SIGINT`, `SIGTERM`, else `signal N`).
#[must_use]
pub fn name(sig: i32) -> String {
    match sig {
        SIGINT => "SIGINT".to_string(),
        SIGTERM => "SIGTERM".to_string(),
        s => format!("signal {s}"),
    }
}

/// The conventional exit status of a process stopped by signal `sig`: 128 + `sig` (130 for
/// SIGINT, 143 for SIGTERM), clamped to 1 … 255.
#[must_use]
pub fn exit_code(sig: i32) -> u8 {
    u8::try_from((128 + sig).clamp(1, 255)).unwrap_or(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exit_codes_are_the_shells() {
        assert_eq!(exit_code(SIGINT), 130);
        assert_eq!(exit_code(SIGTERM), 143);
        assert_eq!(exit_code(10_000), 255);
        assert_eq!(name(SIGTERM), "SIGTERM");
        assert_eq!(SIGINT, libc::SIGINT);
        assert_eq!(SIGTERM, libc::SIGTERM);
    }
}
