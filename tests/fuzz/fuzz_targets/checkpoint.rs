//! A training checkpoint (rpl_train::trpo::checkpoint::Checkpoint::from_bytes): one that loads is saved and
//! loaded back to the same bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_train::trpo::checkpoint::Checkpoint;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz/checkpoint.bin");
    if let Ok(ck) = Checkpoint::from_bytes(data, path) {
        let bytes = ck.to_bytes().expect("a loaded checkpoint saves");
        let again = Checkpoint::from_bytes(&bytes, path).expect("a saved checkpoint loads");
        assert_eq!(again.to_bytes().expect("saves"), bytes);
    }
});
