//! The Kobuki base's feedback stream: frames found (rpl_runtime::kobuki::FrameFinder) and their payloads decoded
//! (FeedbackDecoder), in pieces of any size; and a payload alone (Feedback::parse).
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_runtime::kobuki::{Feedback, FeedbackDecoder, FrameFinder};

fuzz_target!(|data: &[u8]| {
    rpl_fuzz::same_in_any_pieces(FrameFinder::new, data);
    rpl_fuzz::same_in_any_pieces(FeedbackDecoder::new, data);
    let _ = Feedback::parse(data);
});
