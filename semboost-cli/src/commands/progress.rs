//! The progress bars of the sampling commands.

use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar over denoising steps.
pub fn steps_bar(steps: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(steps as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:30}} {{pos}}/{{len}} {what}  {{elapsed_precise}}"
        ))
        .expect("static progress template"),
    );
    bar
}
