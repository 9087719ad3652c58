pub fn placeholder() {}
pub mod check;
pub mod checks;
pub mod exact;
pub mod plot;
pub mod progress;
pub mod report;
pub mod scene_cmd;
