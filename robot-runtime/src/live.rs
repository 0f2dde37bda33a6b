//! `rpl-robot run|replay --live` (the `live` feature): a run's messages streamed to Foxglove as they are
//! recorded, and a recording played to Foxglove at its pace under the viewer's playback controls (rpl-live).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

pub type Viewer = rpl_live::Live;

/// The live view of a run on `addr` (HOST:PORT), its topics advertised from the start.
pub fn serve(addr: &str) -> Result<Viewer, String> {
    let live = rpl_live::Live::serve(addr, rpl_live::Options::new("rpl-robot", rpl_record::ROBOT_TOPICS))
        .map_err(|e| e.to_string())?;
    eprintln!(
        "live view on port {} (Foxglove: Open connection, Foxglove WebSocket)",
        live.port()
    );
    Ok(live)
}

/// The queue a run's session hands its messages to.
pub fn tap(viewer: &Option<Viewer>) -> Option<rpl_record::live::Tap> {
    viewer.as_ref().map(|v| v.tap())
}

/// Delivers what is queued and stops serving; what went through the queue.
pub fn finish(viewer: Option<Viewer>) -> Option<rpl_record::live::Counts> {
    viewer.map(|v| v.finish())
}

/// The live view of a recording: served on `addr` with playback control over its time range.
pub fn serve_recording(addr: &str, messages: &[rpl_record::Recorded]) -> Result<Viewer, String> {
    let range = (
        messages.first().map_or(0, |m| m.log_time),
        messages.last().map_or(0, |m| m.log_time),
    );
    let topics = [rpl_record::ROBOT_TOPICS, rpl_record::EMULATED_TOPICS].concat();
    let options = rpl_live::Options {
        playback: Some(range),
        ..rpl_live::Options::new("rpl-robot replay", &topics)
    };
    rpl_live::Live::serve(addr, options).map_err(|e| e.to_string())
}

/// Plays `file` to the viewers on `addr` at its pace times `speed`, from the first viewer's subscription, under
/// their playback controls, until Ctrl-C.
pub fn play(file: &Path, addr: &str, speed: f64) -> Result<(), String> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(format!("--speed must be a positive number, not {speed}"));
    }
    let bytes = std::fs::read(file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let messages = rpl_record::messages_and_metadata(&bytes).map_err(|e| format!("{}: {e}", file.display()))?;
    let live = serve_recording(addr, &messages)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst)).map_err(|e| e.to_string())?;
    }
    let seconds = messages
        .last()
        .zip(messages.first())
        .map_or(0, |(l, f)| l.log_time - f.log_time) as f64
        / 1e9;
    eprintln!(
        "playing {} ({} messages, {seconds:.1} s) on port {} once a viewer subscribes (Foxglove: Open connection, Foxglove WebSocket); Ctrl-C ends",
        file.display(),
        messages.len(),
        live.port()
    );
    if live.wait_for_viewer(&stop) {
        let played = rpl_live::play(&live, &messages, speed, rpl_live::AtEnd::Wait, &stop);
        eprintln!("played {} messages ({} seeks)", played.messages, played.seeks);
    }
    live.finish();
    Ok(())
}
