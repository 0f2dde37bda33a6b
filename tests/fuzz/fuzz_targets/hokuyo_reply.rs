//! The Hokuyo URG-04LX's SCIP 2.0 replies as the laser's port delivers them (rpl_runtime::hokuyo::ReplyParser).
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_runtime::hokuyo::ReplyParser;

fuzz_target!(|data: &[u8]| {
    rpl_fuzz::same_in_any_pieces(ReplyParser::new, data);
});
