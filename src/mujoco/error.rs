//! Errors from MuJoCo, and the process-wide handlers that replace MuJoCo's
//! default ones (which print and call `exit`).
//!
//! `mju_user_error`/`mju_user_warning` are process globals. The handlers we
//! install are stateless: each records the message in a *thread-local* slot
//! and returns, so several models on several threads never see each other's
//! messages. Every wrapper call that can raise an error checks that slot.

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
    #[error("simulation diverged at t = {time_s:.4} s: {warning} (MuJoCo reset the state)")]
    Diverged { time_s: f64, warning: String },
    #[error("no {kind} named '{name}' in the model")]
    UnknownName { kind: &'static str, name: String },
    #[error("{what}: expected length {expected}, got {got}")]
    Length { what: &'static str, expected: usize, got: usize },
    #[error("this Data hit a MuJoCo error earlier and can no longer be used: {0}")]
    Poisoned(String),
}

pub type MjResult<T> = Result<T, MjError>;

thread_local! {
    static LAST_ERROR: RefCell<Option<String>> = const { RefCell::new(None) };
    static WARNINGS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

unsafe extern "C" fn record_error(msg: *const c_char) {
    let text = if msg.is_null() {
        "unknown MuJoCo error".to_string()
    } else {
        unsafe { CStr::from_ptr(msg) }.to_string_lossy().into_owned()
    };
    LAST_ERROR.with(|e| *e.borrow_mut() = Some(text));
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
        mujoco_sys::mju_user_error = Some(record_error);
        mujoco_sys::mju_user_warning = Some(record_warning);
    });
}

/// Takes the error MuJoCo raised on this thread since the last call, if any.
pub(crate) fn take_error() -> Option<String> {
    LAST_ERROR.with(|e| e.borrow_mut().take())
}

/// Takes the warnings MuJoCo printed on this thread since the last call.
pub fn take_warnings() -> Vec<String> {
    WARNINGS.with(|w| std::mem::take(&mut *w.borrow_mut()))
}

pub(crate) fn check() -> MjResult<()> {
    match take_error() {
        Some(msg) => Err(MjError::Engine(msg)),
        None => Ok(()),
    }
}
