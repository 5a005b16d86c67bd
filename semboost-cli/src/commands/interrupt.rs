//! Ctrl-C (SIGINT) and `kill` (SIGTERM, SIGHUP). One handler for the whole process, installed at
//! start-up ([`install`]):
//!
//! - the long-running commands (synth, train, evaluator train, eval) ask for a flag
//!   ([`ctrl_c_flag`]); the first signal only raises it, and the command's progress callback
//!   stops at its next safe point (after the clip, step or stage in progress), so no output is
//!   left half-written and the command says where it stopped;
//! - every other command, and a second signal, removes the temporaries the process has open
//!   (`semboost_motion::io::temp`: staged outputs, a checkpoint directory being filled) and
//!   exits with 130, so an interrupted `generate` leaves no hidden `.partial-` files.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// The exit status of a process stopped by SIGINT (128 + 2), as shells report it.
const INTERRUPTED_EXIT: i32 = 130;

/// The flag of the running command, when it stops gracefully.
static GRACEFUL: Mutex<Option<Arc<AtomicBool>>> = Mutex::new(None);

/// Installs the process's signal handler. Fails only when another handler is already installed
/// (a library user embedding the CLI); the process then keeps that one.
pub fn install() {
    let _ = ctrlc::set_handler(on_signal);
}

fn on_signal() {
    let flag = GRACEFUL.lock().ok().and_then(|g| g.clone());
    match flag {
        Some(flag) if !flag.swap(true, Ordering::Relaxed) => {
            eprintln!("\ninterrupted: stopping after the current step (again to stop at once)");
        }
        _ => {
            semboost_motion::io::temp::remove_all();
            eprintln!("\ninterrupted: stopped; the outputs it was writing were removed");
            std::process::exit(INTERRUPTED_EXIT);
        }
    }
}

/// A flag that the first Ctrl-C raises instead of stopping the process.
pub fn ctrl_c_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    if let Ok(mut graceful) = GRACEFUL.lock() {
        *graceful = Some(Arc::clone(&flag));
    }
    flag
}

/// `Break` once `flag` is raised, else `Continue` (the answer progress callbacks give).
pub fn continue_unless(flag: &AtomicBool) -> ControlFlow<()> {
    if flag.load(Ordering::Relaxed) {
        ControlFlow::Break(())
    } else {
        ControlFlow::Continue(())
    }
}
