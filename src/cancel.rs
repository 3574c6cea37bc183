//! Cancellation by signal: SIGINT (Ctrl-C) and SIGTERM (what a scheduler
//! sends at its time limit) set a process-wide flag that the long loops poll
//! at their heads (the photon passes, the irradiance-cache fill, the render's
//! tiles and rows, `converge`'s renders), so a signal is honoured within a
//! fraction of a second in every phase. A second signal ends the process at
//! once.
//!
//! The handler is a thread of `signal-hook`'s iterator (no code runs in the
//! signal context here), installed by the command line with [`install`];
//! library users that never install it see [`cancelled`] stay false, or set
//! the flag themselves with [`request`].
//!
//! An interrupted command exits with `128 + signal` (130 for SIGINT, 143 for
//! SIGTERM), the shells' convention, see [`exit_code`].

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static CANCEL: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// The message of a cancelled preprocess or study (see [`check`]).
pub const CANCELLED: &str = "interrupted";

/// SIGINT's number.
pub const SIGINT: i32 = 2;
/// SIGTERM's number.
pub const SIGTERM: i32 = 15;

/// Route SIGINT and SIGTERM to the flag (once per process).
pub fn install() -> Result<(), String> {
    static INSTALLED: AtomicBool = AtomicBool::new(false);
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return Ok(());
    }
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
        .map_err(|e| format!("could not install the signal handler: {e}"))?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                if CANCEL.load(Ordering::SeqCst) {
                    // The second signal: stop now, writing nothing more.
                    eprintln!("{}: stopping at once", name(sig));
                    std::process::exit(128 + sig);
                }
                request(sig);
            }
        })
        .map_err(|e| format!("could not start the signal thread: {e}"))?;
    Ok(())
}

/// Ask the long loops to stop, as signal `sig` would.
pub fn request(sig: i32) {
    SIGNAL.store(sig, Ordering::SeqCst);
    CANCEL.store(true, Ordering::SeqCst);
}

/// Whether a stop was asked for.
#[inline]
pub fn cancelled() -> bool {
    CANCEL.load(Ordering::Relaxed)
}

/// The flag itself, for [`crate::render::render_with`].
pub fn flag() -> &'static AtomicBool {
    &CANCEL
}

/// `Err(CANCELLED)` once a stop was asked for: for a preprocess that must
/// not hand a half-built map (one that would render black) to the render.
pub fn check() -> Result<(), String> {
    if cancelled() {
        Err(CANCELLED.into())
    } else {
        Ok(())
    }
}

/// The signal that asked for the stop, if any.
pub fn signal() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// A signal's name.
pub fn name(sig: i32) -> String {
    match sig {
        SIGINT => "SIGINT".into(),
        SIGTERM => "SIGTERM".into(),
        s => format!("signal {s}"),
    }
}

/// The exit status of an interrupted command: 128 + the signal's number.
pub fn exit_code() -> u8 {
    (128 + signal().unwrap_or(SIGINT)).clamp(0, 255) as u8
}
