//! SIGINT and SIGTERM: the first asks the running solve or simulation to stop at the end of its
//! current iteration or step (its best iterate is then written with status `interrupted`); a
//! second one ends the process at once (exit status 128 + the signal number, as a shell
//! reports a killed process), leaving any earlier result untouched.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// Set by the first SIGINT or SIGTERM.
pub static STOP: AtomicBool = AtomicBool::new(false);
/// The signal that set [`STOP`].
static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    // Only async-signal-safe operations: atomics and _exit.
    if STOP.swap(true, Ordering::SeqCst) {
        unsafe { libc::_exit(128 + sig) };
    }
    SIGNAL.store(sig, Ordering::SeqCst);
}

/// Installs the handlers.
pub fn install() {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only touches atomics and calls _exit, both async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// The exit status of a run stopped by a signal: 130 for SIGINT, 143 for SIGTERM; `None` if no
/// signal arrived.
pub fn exit_status() -> Option<u8> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some((128 + s) as u8),
    }
}
