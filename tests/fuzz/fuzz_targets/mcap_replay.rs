//! A recording given to `rpl-robot replay` (rpl_runtime::session::replay): any bytes give a report or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = rpl_runtime::session::replay(data);
});
