//! Errors from MuJoCo, and the process-wide handlers that replace MuJoCo's
//! default ones (which print and call `exit`).
//!
//! `mju_user_error`/`mju_user_warning` are process globals. The warning
//! handler records the message in a *thread-local* slot and returns, so
//! several models on several threads never see each other's warnings.
//!
//! The error handler does not return: MuJoCo documents `mju_error` as "does
//! not return to caller", and the engine code after it relies on that (for
//! example `mj_stackAlloc` goes on to hand out memory past the end of the
//! stack). Unwinding a Rust panic (`extern "C-unwind"`) through MuJoCo's C
//! frames is undefined behaviour (MuJoCo's C engine promises no unwinding
//! support; its own Python bindings say the same of C++ exceptions and
//! `longjmp` out of the handler to a `setjmp` taken just outside the engine
//! call). blimpsim does that in C: `mujoco-sys/guard.c` installs the
//! handler and runs each engine call of [`crate::mujoco::Data`] under a
//! `setjmp`, so only MuJoCo's frames are skipped, and the call returns
//! [`MjError::EngineFault`] with the engine's message after the data is
//! reset. An error outside a guarded call (MuJoCo's renderer, say) has no
//! way back: the fallback below prints it with a clear prefix and aborts.
//! (During `mj_loadXML` MuJoCo's compiler installs its own throwing
//! handler, so compile-time errors come back as a [`MjError::Load`].)

use std::cell::RefCell;
use std::ffi::CStr;
use std::os::raw::c_char;
use std::path::PathBuf;
use std::sync::Once;

#[derive(Debug, thiserror::Error)]
pub enum MjError {
    #[error("cannot load MuJoCo model {path}: {message}")]
    Load { path: PathBuf, message: String },
    #[error("MuJoCo error: {0}")]
    Engine(String),
    #[error("MuJoCo engine error at t = {time_s:.4} s: {message} (the simulation state was reset{hint})")]
    EngineFault { time_s: f64, message: String, hint: &'static str },
    #[error("simulation diverged at t = {time_s:.4} s: {warning} (MuJoCo reset the state)")]
    Diverged { time_s: f64, warning: String },
    #[error("no {kind} named '{name}' in the model")]
    UnknownName { kind: &'static str, name: String },
    #[error("{what}: expected length {expected}, got {got}")]
    Length { what: &'static str, expected: usize, got: usize },
}

pub type MjResult<T> = Result<T, MjError>;

thread_local! {
    static WARNINGS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// The prefix of the line printed before an engine error outside a guarded
/// call aborts the process.
pub const FATAL_PREFIX: &str = "blimpsim: fatal MuJoCo engine error";

unsafe extern "C" fn abort_on_error(msg: *const c_char) {
    let text =
        if msg.is_null() { "unknown MuJoCo error".into() } else { unsafe { CStr::from_ptr(msg) }.to_string_lossy() };
    // Not eprintln!: it panics when stderr is closed, and nothing may unwind here.
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "{FATAL_PREFIX}: {text}\nMuJoCo cannot continue after an engine error (its state is invalid); aborting. \
         If the model sets <size nstack=...>, raise it."
    );
    std::process::abort();
}

unsafe extern "C" fn record_warning(msg: *const c_char) {
    if msg.is_null() {
        return;
    }
    let text = unsafe { CStr::from_ptr(msg) }.to_string_lossy().into_owned();
    WARNINGS.with(|w| {
        let mut w = w.borrow_mut();
        // Bounded: a diverging loop must not grow memory without limit.
        if w.len() < 64 {
            w.push(text);
        }
    });
}

static INSTALL: Once = Once::new();

/// Installs the recording handlers once per process. Called by every
/// constructor in this module, so users never need to call it.
pub(crate) fn install_handlers() {
    INSTALL.call_once(|| unsafe {
        mujoco_sys::blimpsim_install_error_handler(Some(abort_on_error));
        mujoco_sys::mju_user_warning = Some(record_warning);
    });
}

/// What a user can do about an engine error's message.
pub(crate) fn engine_hint(message: &str) -> &'static str {
    if message.contains("Stack overflow") || message.contains("stack") {
        "; the model's <size nstack=...> is too small for this state: raise it"
    } else {
        ""
    }
}

/// Takes the warnings MuJoCo printed on this thread since the last call.
pub fn take_warnings() -> Vec<String> {
    WARNINGS.with(|w| std::mem::take(&mut *w.borrow_mut()))
}
