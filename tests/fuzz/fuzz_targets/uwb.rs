//! The DWM1001: TLV responses of the API (rpl_runtime::uwb::parse_pos_get, parse_loc_get) and the listener's
//! shell lines, one (parse_line) and as a stream in pieces of any size (ListenerDecoder).
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_runtime::uwb::{parse_line, parse_loc_get, parse_pos_get, ListenerDecoder};

fuzz_target!(|data: &[u8]| {
    let _ = parse_pos_get(data);
    let _ = parse_loc_get(data);
    if let Ok(line) = core::str::from_utf8(data) {
        let _ = parse_line(line);
    }
    rpl_fuzz::same_in_any_pieces(ListenerDecoder::new, data);
});
