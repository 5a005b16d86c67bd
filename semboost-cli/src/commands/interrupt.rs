//! Ctrl-C for the long-running commands (synth, train, evaluator train, eval): the handler only
//! raises a flag, and the command's progress callback stops at its next safe point (after the
//! clip, step or stage in progress), so no output is left half-written.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A flag that Ctrl-C (SIGINT) raises. Installing the handler can fail only when another one is
/// already installed in this process; the command then runs without graceful interruption.
pub fn ctrl_c_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let raised = Arc::clone(&flag);
    let _ = ctrlc::set_handler(move || raised.store(true, Ordering::Relaxed));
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
